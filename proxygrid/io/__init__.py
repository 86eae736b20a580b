"""Meshes and frames in and out: `Mesh` and its weld (`mesh`, `weld`), loading and saving (`files`), the
OBJ and PLY readers and writers (`obj`, `ply`, sharing `_meshfile`), a file's own numbering (`layout`),
atomic writes (`atomic`), frame sequences and the USD and PC2 caches (`frame_writers`, `usd`, `pc2`).
"""
