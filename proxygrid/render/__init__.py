"""Pictures with pyvista, imported only when something renders: `frames.render_frames` (a scene's frames
to PNGs and movies), its options (`options`), camera (`camera`), plotter (`stage`), force overlays
(`overlays`), files (`pictures`), the loop (`sequence`), and the interactive window (`view`).
"""
