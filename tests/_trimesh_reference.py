"""The arrays trimesh (``process=False``) reads from a mesh file, joined as proxygrid joined them when it
parsed files through trimesh: the reference that proxygrid's own OBJ and PLY readers must match."""

import warnings

import numpy as np


def trimesh_arrays(path):
    """(vertices, faces, uv or None, normals or None) as trimesh loads `path`."""
    import trimesh

    suffix = path.suffix.lower()
    if suffix == ".obj":
        kwargs = {"skip_materials": True}
    else:  # per-corner texcoords need trimesh's split; per-vertex UVs must keep the stored order
        header = path.read_bytes().split(b"end_header")[0]
        kwargs = {"fix_texture": b" texcoord" in header}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = trimesh.load_scene(str(path), file_type=suffix[1:], process=False, **kwargs)
    geoms = [g for g in scene.geometry.values() if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    vertices, faces, uvs, normals = [], [], [], []
    offset = 0
    for g in geoms:
        vertices.append(np.asarray(g.vertices))
        faces.append(np.asarray(g.faces) + offset)
        offset += len(g.vertices)
        uv = getattr(g.visual, "uv", None)
        uvs.append(None if uv is None or np.shape(uv) != (len(g.vertices), 2) else np.asarray(uv))
        normals.append(np.asarray(g.vertex_normals) if "vertex_normals" in g._cache else None)
    return (
        np.concatenate(vertices),
        np.concatenate(faces),
        None if any(u is None for u in uvs) else np.concatenate(uvs),
        None if any(n is None for n in normals) else np.concatenate(normals),
    )


def assert_same_as_trimesh(path, arrays):
    """`arrays` (a reader's MeshArrays) equal trimesh's load of `path`, bit for bit."""
    vertices, faces, uv, normals = trimesh_arrays(path)
    np.testing.assert_array_equal(arrays.vertices, vertices)
    np.testing.assert_array_equal(arrays.faces, faces)
    for ours, theirs in ((arrays.uv, uv), (arrays.normals, normals)):
        assert (ours is None) == (theirs is None)
        if ours is not None:
            np.testing.assert_array_equal(ours, theirs)
