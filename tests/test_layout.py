"""The tree reads as the architecture (issue 27): subpackages by job, a small public top level, no
import cycles, arrows one way (proxygrid -> solver, transfer; those two know nothing of proxygrid or
of each other), and every package installed without being listed by hand."""

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("proxygrid", "solver", "transfer")
#: proxygrid's subpackages, each a job (DESIGN.md "Layout").
SUBPACKAGES = {"cli", "farm", "forces", "io", "pipeline", "render", "scene"}
MAX_TOP_LEVEL_MODULES = 12


def _module_name(path: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    is_package = parts[-1] == "__init__"
    return ".".join(parts[:-1] if is_package else parts), is_package


def _modules() -> dict[str, tuple[Path, bool]]:
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            name, is_package = _module_name(path)
            found[name] = (path, is_package)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module -> the project's modules it imports: every import statement, at the top, inside a
    function or under ``if TYPE_CHECKING``; ``from p import x`` is the module p.x where that exists."""
    modules = _modules()
    graph: dict[str, set[str]] = {}
    for name, (path, is_package) in modules.items():
        package = name if is_package else name.rpartition(".")[0]
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join(base + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            else:
                continue
            for target in targets:
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    deps.add(target)
        graph[name] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle_and_passes_a_chain():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_the_import_graph_sees_imports_inside_functions_and_from_a_package():
    graph = import_graph()
    # cmd_sweep imports the sweep driver inside the function
    assert "proxygrid.farm.sweep" in graph["proxygrid.cli.sweep"]
    # "from .flatten import x" inside the pipeline is the flatten package; "from . import obj" the module
    assert "proxygrid.io.obj" in graph["proxygrid.io.files"]


def test_no_import_cycles():
    assert cycles(import_graph()) == []


@pytest.mark.parametrize("package", ["solver", "transfer"])
def test_solver_and_transfer_import_neither_proxygrid_nor_each_other(package):
    other = {"solver": "transfer", "transfer": "solver"}[package]
    bad = {
        (name, dep) for name, deps in import_graph().items() if name.split(".")[0] == package
        for dep in deps if dep.split(".")[0] in ("proxygrid", other)
    }
    assert bad == set()


def test_the_top_level_is_the_public_face_and_the_rest_is_in_subpackages():
    top = ROOT / "proxygrid"
    modules = sorted(p.name for p in top.glob("*.py"))
    assert len(modules) <= MAX_TOP_LEVEL_MODULES, modules
    packages = {p.name for p in top.iterdir() if (p / "__init__.py").exists()}
    assert packages == SUBPACKAGES
    # a prefix shared by several top-level files is a folder asking to exist
    stems = [Path(m).stem.strip("_") for m in modules]
    prefixes = [s.split("_")[0] for s in stems if "_" in s]
    assert all(prefixes.count(p) == 1 for p in prefixes), modules


def test_every_folder_with_code_is_a_package():
    loose = [str(d.relative_to(ROOT)) for package in PACKAGES for d in (ROOT / package).rglob("*")
             if d.is_dir() and d.name != "__pycache__" and any(d.glob("*.py")) and not (d / "__init__.py").exists()]
    assert loose == []


def test_pyproject_finds_every_package_and_names_its_licence_by_spdx():
    setuptools = pytest.importorskip("setuptools")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    tool = project["tool"]["setuptools"]
    assert "find" in tool["packages"]  # found, not listed
    found = set(setuptools.find_packages(str(ROOT), include=tool["packages"]["find"]["include"]))
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for package in PACKAGES
               for p in (ROOT / package).rglob("__init__.py")}
    assert found == on_disk
    assert project["project"]["license"] == "MIT"
