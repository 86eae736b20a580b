"""The shape of the code (issue 13): small functions and modules, each user-named choice in one
registry, and a deform() whose data passes the pipeline's stages once, in DESIGN.md's order."""

import ast
import sys
from pathlib import Path

import pytest

import proxygrid as pg
from _sheets import sheet
from proxygrid.registry import FORCE_KINDS, PROJECTIONS, REGIONS

PACKAGES = ("proxygrid", "solver", "transfer")
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 600


def _modules(*packages):
    for pkg in packages:
        yield from sorted(Path(pkg).rglob("*.py"))


def test_no_function_over_80_lines_and_no_module_over_600():
    long_functions, long_modules = [], []
    for path in _modules(*PACKAGES):
        text = path.read_text()
        if len(text.splitlines()) > MAX_MODULE_LINES:
            long_modules.append(f"{path}: {len(text.splitlines())} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_FUNCTION_LINES:
                    long_functions.append(f"{path}:{node.lineno} {node.name}: {length} lines")
    assert long_functions == [] and long_modules == []


def _string_constants(tree: ast.AST) -> set[str]:
    """The string constants of a module, docstrings left out."""
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docstrings.add(id(first.value))
    return {
        n.value for n in ast.walk(tree)
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docstrings
    }


@pytest.mark.parametrize("name", sorted({*PROJECTIONS, *FORCE_KINDS, *REGIONS}))
def test_every_projection_force_kind_and_region_name_is_a_literal_in_the_registry_only(name):
    where = [str(p) for p in _modules("proxygrid") if name in _string_constants(ast.parse(p.read_text()))]
    assert where == [str(Path("proxygrid") / "registry.py")]


#: The pipeline's stages (DESIGN.md "From mesh to grid and back") and the modules of each.
STAGES = {
    "select": ("proxygrid.pipeline.select",),
    "cut": ("proxygrid.pipeline.cut",),
    "flatten": ("proxygrid.pipeline.flatten",),
    "grid": ("proxygrid.pipeline.grid", "proxygrid.pipeline.true_edge", "proxygrid.pipeline.surface_metric"),
    "solve": ("proxygrid.pipeline.solve",),
    "transfer": ("proxygrid.pipeline.writeback",),
}
#: What drives the stages.
ORCHESTRATORS = ("proxygrid.deform", "proxygrid.pipeline.run", "proxygrid.scene.scene")
#: Reading a hand-off's derived values is not a stay in the stage that made it.
ACCESSORS = ("ProxyGrid.h", "ProxyGrid.shape", "ProxyGrid.edge_for", "Cut.n_real", "Cut.values")


def _stage(module: str) -> str | None:
    for stage, prefixes in STAGES.items():
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return stage
    return None


def trace_stages(call) -> list[str]:
    """The stages entered, in order (repeats in a row merged): a call counts where it goes from
    a module of one stage (or an orchestrator) into a module of another stage."""
    seen: list[str] = []

    def profile(frame, event, arg):
        if event != "call" or frame.f_back is None:
            return
        callee = _stage(frame.f_globals.get("__name__", ""))
        if callee is None:
            return
        caller_module = frame.f_back.f_globals.get("__name__", "")
        caller = _stage(caller_module)
        if caller == callee or (caller is None and not caller_module.startswith(ORCHESTRATORS)):
            return
        if frame.f_code.co_qualname in ACCESSORS and caller is not None:
            return
        if not seen or seen[-1] != callee:
            seen.append(callee)

    sys.setprofile(profile)
    try:
        call()
    finally:
        sys.setprofile(None)
    return seen


def test_the_mesh_passes_each_stage_once_in_design_order():
    v, f = sheet(21, 1.0)
    v[:, 2] = 0.05 * v[:, 0] ** 2  # gently curved, one piece
    mesh = pg.load_mesh((v, f))
    force = pg.Force([0.0, 0.0, 0.0], [0, 0, -1], 1.0, 0.1, 0.3)
    pg.deform(mesh, [force], resolution=17)  # the mesh's one-time preparation, not traced
    for projection in ("conformal", "boundary-first"):
        stages = trace_stages(lambda p=projection: pg.deform(mesh, [force], resolution=17, projection=p))
        assert stages == list(STAGES)
