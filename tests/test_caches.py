"""Animated caches (issue 17): USD read back with pxr, PC2 read back from its documented layout, both
equal to the OBJ frames of the same run."""

import struct
from pathlib import Path

import numpy as np
import pxr  # noqa: F401  (the usd extra is in the test extra: missing is a failure, not a skip)
import pytest

from _assets import write_quad_obj
from proxygrid import load_mesh
from proxygrid.cli.main import main


FLAGS = ["--center", "0,0,0", "--direction", "0,0,-1", "--magnitude", "50", "--force-radius", "0.3",
         "--deform-radius", "0.7", "--resolution", "9", "--damping", "20", "--fps", "30", "--start-frame", "3"]
FIRST, LAST = 1, 24


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One scene written as OBJ frames, as USD and as PC2."""
    folder = tmp_path_factory.mktemp("caches")
    source = write_quad_obj(folder / "sheet.obj")
    for fmt in ("obj", "usd", "pc2"):
        assert main(["deform", str(source), *FLAGS, "--frames", f"{FIRST}:{LAST}", "--out", str(folder / fmt),
                     "--format", fmt, "-q"]) == 0
    frames = {k: load_mesh(folder / "obj" / f"sheet.{k:04d}.obj").layout.positions for k in range(FIRST, LAST + 1)}
    return folder, load_mesh(source), frames


def test_usd_points_at_every_frame_equal_the_obj_frames(runs):
    from pxr import Usd, UsdGeom

    folder, mesh, frames = runs
    stage = Usd.Stage.Open(str(folder / "usd" / "sheet.usd"))
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (FIRST, LAST)
    assert stage.GetTimeCodesPerSecond() == 30 and stage.GetFramesPerSecond() == 30
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    geom = UsdGeom.Mesh(stage.GetDefaultPrim().GetChildren()[0])
    points = geom.GetPointsAttr()
    samples = points.GetTimeSamples()
    assert samples[0] == FIRST and samples[-1] == LAST and len(samples) < len(frames)  # the rest frames share
    for k, expected in frames.items():  # sampled or interpolated
        np.testing.assert_array_equal(np.array(points.Get(k)), expected.astype(np.float32))
        lo, hi = np.array(geom.GetExtentAttr().Get(k))
        assert np.all(lo <= expected.min(axis=0) + 1e-6) and np.all(hi >= expected.max(axis=0) - 1e-6)
    layout = mesh.layout
    np.testing.assert_array_equal(np.array(geom.GetFaceVertexCountsAttr().Get()), layout.sizes)
    np.testing.assert_array_equal(np.array(geom.GetFaceVertexIndicesAttr().Get()), layout.corner_position)
    st = UsdGeom.PrimvarsAPI(geom).GetPrimvar("st")
    assert st and st.GetInterpolation() == UsdGeom.Tokens.faceVarying
    per_corner = layout.uv_values[layout.corner_uv].astype(np.float32)
    np.testing.assert_array_equal(np.array(st.ComputeFlattened()), per_corner)


def read_pc2(path: Path) -> tuple[float, float, np.ndarray]:
    """POINTCACHE2 as documented: char[12] signature, int32 version, int32 points, float32 start frame,
    float32 sample rate, int32 samples; then samples x points x 3 float32, little endian."""
    data = path.read_bytes()
    signature, version, points, start, rate, samples = struct.unpack("<12siiffi", data[:32])
    assert signature == b"POINTCACHE2\0" and version == 1
    assert len(data) == 32 + samples * points * 12
    return start, rate, np.frombuffer(data[32:], dtype="<f4").reshape(samples, points, 3)


def test_pc2_equals_the_obj_frames_and_its_rest_mesh_is_the_input_numbering(runs):
    folder, mesh, frames = runs
    start, rate, cache = read_pc2(folder / "pc2" / "sheet.pc2")
    assert (start, rate, len(cache)) == (FIRST, 1.0, len(frames))
    for i, expected in enumerate(frames.values()):
        np.testing.assert_array_equal(cache[i], expected.astype(np.float32))
    rest = load_mesh(folder / "pc2" / "sheet.obj")
    np.testing.assert_array_equal(rest.layout.positions, mesh.layout.positions)
    np.testing.assert_array_equal(rest.layout.corner_position, mesh.layout.corner_position)


def test_write_frames_from_python_usda_and_a_frame_between_equal_neighbours(tmp_path):
    from proxygrid.io.frame_writers import write_frames

    mesh = load_mesh(write_quad_obj(tmp_path / "sheet.obj"))
    a, b = mesh.vertices, mesh.vertices + [0.0, 0.0, 0.5]
    frames = [(1, a), (2, a), (3, a), (4, b), (5, b), (6, a)]  # frame 2 is the only one left out
    (path,) = write_frames(tmp_path / "anim.usda", mesh, frames, fps=25)
    assert path.read_text().startswith("#usda")
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    points = UsdGeom.Mesh(stage.GetDefaultPrim().GetChildren()[0]).GetPointsAttr()
    assert points.GetTimeSamples() == [1, 3, 4, 5, 6] and stage.GetTimeCodesPerSecond() == 25
    for k, v in frames:
        np.testing.assert_array_equal(np.array(points.Get(k)), mesh.file_vertices(v).astype(np.float32))


def test_a_usd_layer_that_does_not_save_is_one_error_and_leaves_nothing(tmp_path, monkeypatch):
    from pxr import Sdf

    from proxygrid import MeshError
    from proxygrid.io.frame_writers import write_frames

    mesh = load_mesh(write_quad_obj(tmp_path / "sheet.obj"))
    monkeypatch.setattr(Sdf.Layer, "Save", lambda self, *args: False)
    with pytest.raises(MeshError, match=r"anim\.usd: cannot write: USD did not save"):
        write_frames(tmp_path / "anim.usd", mesh, [(1, mesh.vertices), (2, mesh.vertices + 0.1)], fps=25)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sheet.obj"]


def test_usd_without_usd_core_is_one_line_naming_the_extra(tmp_path, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pxr" else real(name, *a))
    source = write_quad_obj(tmp_path / "sheet.obj")
    assert main(["deform", str(source), *FLAGS, "--frames", "1:3", "--out", str(tmp_path / "out"),
                 "--format", "usd", "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'needs the usd extra: python -m pip install -e ".[usd]" (or pip install ' \
        'usd-core)' in err
    assert not (tmp_path / "out").exists()
