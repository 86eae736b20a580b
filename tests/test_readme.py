"""The README as the user reads it (issue 27): every shell command and Python block of README.md runs
as written, in order, in a temporary folder laid out like the project (``proj/`` holding a copy of
data/, ``shared/`` beside it linking to the real ../shared, so ``../shared/meshes/spot.obj`` resolves);
the quick start says exactly what .ci/run runs; the README stays under 15 KB; the docs pages exist and
are linked from it; every relative link of the README and of docs/ reaches a file and a heading.

Two lines of the README are not run here, and are checked instead: the quick start's install (CI runs
it before the tests) and its test command (this test runs inside it). The one interactive command,
``proxygrid view``, runs as written on a virtual display (Xvfb, started here): the test waits for its
window, closes it as a user closes a window (WM_DELETE_WINDOW) and expects exit status 0. Without Xvfb
that block is skipped, and with CI=true it fails (as tests/test_view.py)."""

import ctypes
import ctypes.util
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _display import virtual_display

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
CI_RUN = ROOT / ".ci" / "run"
DOCS = ("guide", "solver", "formats", "architecture", "benchmarks")
MAX_BYTES = 15_000
SHELL = ("bash", "sh", "shell", "console")
INSTALL = 'python -m pip install -e ".[test]"'
TEST_COMMAND = "python -m pytest -q"
INTERACTIVE = "proxygrid view "
WINDOW_TITLE = "proxygrid view "
TIMEOUT = 300
#: Files the README says its commands write (each named in the README), checked once they have run.
WRITTEN = ("proxygrid-demo/sheet.0060.obj", "proxygrid-demo/sheet.0001.png", "spot-pushed.obj",
           "press/sheet.0001.png", "spot-dent/spot.static.obj", "press-sweep/sweep.csv", "demo-usd/sheet.usd",
           "data/frames/sheet.0048.obj")


def fenced(text: str, languages: tuple[str, ...]) -> list[tuple[str, str]]:
    """The (language, body) of every fenced block of ``text`` in one of ``languages``, in order."""
    found = re.finditer(r"^```(\w*)[ \t]*\n(.*?)^```[ \t]*$", text, flags=re.M | re.S)
    return [(m[1], m[2]) for m in found if m[1] in languages]


def commands(block: str) -> list[str]:
    """A shell block's commands: continued lines joined, blank lines and comments dropped."""
    joined = re.sub(r"\\\n\s*", "", block)
    return [line.strip() for line in joined.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def section(text: str, heading: str) -> str:
    start = text.index(f"\n{heading}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else len(text)]


TEXT = README.read_text("utf-8")
BLOCKS = fenced(TEXT, SHELL + ("python",))
#: What this module has run (a block's index, "scene file") in the shared project folder.
RAN: set = set()


# ----------------------------------------------------------------------------------------------
# the folder the commands run in, and a virtual display for the window


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    """tmp/proj (a copy of data/) beside tmp/shared (a link to the real ../shared); commands run in proj."""
    top = tmp_path_factory.mktemp("readme")
    proj = top / "proj"
    shutil.copytree(ROOT / "data", proj / "data")
    (top / "shared").symlink_to((ROOT / ".." / "shared").resolve(), target_is_directory=True)
    return proj


def environment(**extra: str) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), **extra}


@pytest.fixture(scope="module")
def xvfb():
    """A virtual X display (":N") for the module."""
    with virtual_display() as display:
        yield display


class _ClientMessage(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("serial", ctypes.c_ulong), ("send_event", ctypes.c_int),
                ("display", ctypes.c_void_p), ("window", ctypes.c_ulong), ("message_type", ctypes.c_ulong),
                ("format", ctypes.c_int), ("data", ctypes.c_long * 5)]


class _XEvent(ctypes.Union):
    _fields_ = [("xclient", _ClientMessage), ("pad", ctypes.c_long * 24)]


def _x11():
    x = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
    win, ptr = ctypes.c_ulong, ctypes.c_void_p
    x.XOpenDisplay.restype, x.XOpenDisplay.argtypes = ptr, [ctypes.c_char_p]
    x.XDefaultRootWindow.restype, x.XDefaultRootWindow.argtypes = win, [ptr]
    x.XQueryTree.argtypes = [ptr, win, ctypes.POINTER(win), ctypes.POINTER(win),
                             ctypes.POINTER(ctypes.POINTER(win)), ctypes.POINTER(ctypes.c_uint)]
    x.XFetchName.argtypes = [ptr, win, ctypes.POINTER(ctypes.c_char_p)]
    x.XInternAtom.restype, x.XInternAtom.argtypes = ctypes.c_ulong, [ptr, ctypes.c_char_p, ctypes.c_int]
    x.XSendEvent.argtypes = [ptr, win, ctypes.c_int, ctypes.c_long, ctypes.POINTER(_XEvent)]
    x.XFree.argtypes, x.XFlush.argtypes, x.XCloseDisplay.argtypes = [ptr], [ptr], [ptr]
    return x


def top_windows(display: str) -> dict[str, int]:
    """The named top-level windows of an X display (no window manager: the root's children)."""
    x = _x11()
    d = x.XOpenDisplay(display.encode())
    assert d, f"cannot open the virtual display {display}"
    root, parent = ctypes.c_ulong(), ctypes.c_ulong()
    kids, n = ctypes.POINTER(ctypes.c_ulong)(), ctypes.c_uint()
    x.XQueryTree(d, x.XDefaultRootWindow(d), ctypes.byref(root), ctypes.byref(parent), ctypes.byref(kids),
                 ctypes.byref(n))
    named = {}
    for k in range(n.value):
        name = ctypes.c_char_p()
        if x.XFetchName(d, kids[k], ctypes.byref(name)) and name.value:
            named[name.value.decode()] = kids[k]
    if kids:
        x.XFree(kids)
    x.XCloseDisplay(d)
    return named


def close_window(display: str, window: int) -> None:
    """Ask a window to close, as a window manager's close button does (WM_PROTOCOLS, WM_DELETE_WINDOW)."""
    x = _x11()
    d = x.XOpenDisplay(display.encode())
    event = _XEvent()
    event.xclient.type = 33  # ClientMessage
    event.xclient.window = window
    event.xclient.message_type = x.XInternAtom(d, b"WM_PROTOCOLS", 0)
    event.xclient.format = 32
    event.xclient.data[0] = x.XInternAtom(d, b"WM_DELETE_WINDOW", 0)
    x.XSendEvent(d, window, 0, 0, ctypes.byref(event))
    x.XFlush(d)
    x.XCloseDisplay(d)


# ----------------------------------------------------------------------------------------------
# running what the README says


def run_shell(command: str, cwd: Path) -> None:
    result = subprocess.run(command, shell=True, executable="/bin/bash", cwd=cwd, env=environment(),
                            capture_output=True, text=True, timeout=TIMEOUT)
    assert result.returncode == 0, (f"README command failed (exit {result.returncode}): {command}\n"
                                    f"stdout: {result.stdout[-2000:]}\nstderr: {result.stderr[-2000:]}")


def run_interactive(command: str, cwd: Path, display: str) -> None:
    """The view as written, on the virtual display: its window opens, is closed, and it exits 0."""
    env = environment(DISPLAY=display)
    env.pop("VTK_DEFAULT_OPENGL_WINDOW", None)
    proc = subprocess.Popen(command, shell=True, executable="/bin/bash", cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + TIMEOUT
        windows = {}
        while proc.poll() is None and time.monotonic() < deadline:
            windows = {k: w for k, w in top_windows(display).items() if k.startswith(WINDOW_TITLE)}
            if windows:
                break
            time.sleep(0.2)
        assert proc.poll() is None and windows, f"no window opened for: {command}\n{proc.communicate()[1][-2000:]}"
        time.sleep(0.5)  # open, and left open a moment, as a user would
        assert proc.poll() is None, f"the window closed by itself: {command}"
        for window in windows.values():
            close_window(display, window)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, f"README command failed (exit {proc.returncode}): {command}\n{out}\n{err}"
    assert "Traceback" not in err and "proxygrid: error" not in err, err


def quick_start() -> list[str]:
    (lang, block), *_ = fenced(section(TEXT, "## Quick start"), SHELL)
    return commands(block)


def test_the_quick_start_is_what_ci_runs():
    """The quick start's install and test lines are the lines .ci/run runs, verbatim and in order."""
    lines = quick_start()
    assert lines[0].startswith(INSTALL) and lines[-1] == TEST_COMMAND, lines
    ci = [line.strip() for line in CI_RUN.read_text().splitlines()]
    assert [line for line in ci if line in lines] == lines, "the README's quick start is not what .ci/run runs"
    assert not [line for line in ci if ("pip install" in line or "pytest" in line) and line not in lines]
    assert re.findall(r"^## (.+)$", TEXT, flags=re.M)[0] == "Quick start"  # the first section


@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=[f"{i}-{lang}" for i, (lang, _) in enumerate(BLOCKS)])
def test_every_readme_block_runs_as_written(index, project, request):
    lang, block = BLOCKS[index]
    RAN.add(index)
    if lang == "python":
        result = subprocess.run([sys.executable, "-c", block], cwd=project, env=environment(),
                                capture_output=True, text=True, timeout=TIMEOUT)
        assert result.returncode == 0, f"README Python block {index} failed:\n{block}\n{result.stderr[-3000:]}"
        about = re.search(r"print\(.*#\s*about\s+([-+0-9.eE]+)\s*$", block.strip().splitlines()[-1])
        if about:  # the number the example ends with
            got = float(result.stdout.split()[-1])
            assert abs(got / float(about[1]) - 1) < 0.05, f"printed {got}, the README says about {about[1]}"
        return
    for command in commands(block):
        if command == TEST_COMMAND:
            continue  # the test suite itself: this test runs inside it
        if command.startswith(INSTALL + " && "):
            command = command[len(INSTALL + " && "):]  # installed already (CI installs first)
        if command.startswith(INTERACTIVE):
            run_interactive(command, project, request.getfixturevalue("xvfb"))
        else:
            run_shell(command, project)


def test_exactly_one_interactive_command():
    """Every command that needs a person at a screen is known here (and run on a virtual display)."""
    shell = [c for lang, b in BLOCKS if lang != "python" for c in commands(b)]
    assert [c for c in shell if c.startswith(INTERACTIVE)] == ["proxygrid view data/sheet.obj data/demo.toml "
                                                               "--save my-scene.toml"]
    assert not [c for c in shell if "view" in c.split()[:2] and not c.startswith(INTERACTIVE)]


def test_the_scene_file_example_runs_as_the_readme_says(project):
    """The scene file of "Scene files", saved as data/finger.toml, runs with `proxygrid run data/finger.toml`."""
    (lang, example), *_ = fenced(section(TEXT, "## Scene files"), ("toml",))
    assert "Saved as `data/finger.toml`, `proxygrid run data/finger.toml` writes" in TEXT
    RAN.add("scene file")
    (project / "data" / "finger.toml").write_text(example)
    run_shell("proxygrid run data/finger.toml -q", project)


def test_the_files_the_readme_names_are_written(project):
    """After every block (this runs after them): what the README says the commands write is there."""
    if len(RAN) < len(BLOCKS) + 1:
        pytest.skip("needs the README's blocks and scene file run first (run the whole module)")
    for path in WRITTEN:
        assert path.split("/")[-1] in TEXT, path
        assert (project / path).is_file(), f"{path}: not written"


# ----------------------------------------------------------------------------------------------
# size, pages and links


def test_the_readme_is_at_most_15_kb():
    assert README.stat().st_size <= MAX_BYTES, f"README.md is {README.stat().st_size} bytes"


def test_the_docs_pages_exist_are_linked_and_each_says_its_question():
    targets = {target.split("#")[0] for target in links(TEXT)}
    for page in DOCS:
        path = ROOT / "docs" / f"{page}.md"
        assert path.is_file(), path
        assert f"docs/{page}.md" in targets, f"the README does not link docs/{page}.md"
        body = path.read_text("utf-8").split("\n\n")
        assert body[0].startswith("# ") and "?" in body[1].split(". ")[0], f"{page}.md: no question first"


def links(text: str) -> list[str]:
    """The targets of a Markdown text's links and images, outside code."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    return re.findall(r"\]\(([^)\s]+)\)", text)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lowercase, punctuation but - and _ dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.replace("`", "").strip().lower()).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = re.sub(r"^```.*?^```", "", path.read_text("utf-8"), flags=re.M | re.S)
    seen: dict[str, int] = {}
    found = set()
    for heading in re.findall(r"^#{1,6} +(.+?) *#*$", text, flags=re.M):
        s = slug(heading)
        found.add(s if s not in seen else f"{s}-{seen[s]}")
        seen[s] = seen.get(s, 0) + 1
    return found


@pytest.mark.parametrize("page", ["README.md"] + [f"docs/{p.name}" for p in sorted((ROOT / "docs").glob("*.md"))])
def test_every_relative_link_lands(page):
    source = ROOT / page
    broken = []
    for target in links(source.read_text("utf-8")):
        if re.match(r"[a-z]+:", target):
            continue  # http(s), mailto: not checked here
        file, _, anchor = target.partition("#")
        dest = (source.parent / file).resolve() if file else source
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {dest.name}")
    assert not broken, f"{page}: " + "; ".join(broken)
