"""Time: `Scene` (frames stepped on the grids, `scene`), its frames (`frames`), plastic flow (`plastic`),
keyframed values (`keyframes`), and scene files read and written (`scenefile`, `scenefile_write`).
"""
