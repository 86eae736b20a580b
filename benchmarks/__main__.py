"""The benchmark suite: every study, its tables printed and written as CSV, its plots as PNG.

    python -m benchmarks [--quick] [--out DIR] [--only NAME ...]

from the project root. ``--quick`` uses small grids and meshes (under two minutes on two cores; the
test suite runs it); without it the full sizes (tens of minutes). DIR defaults to ``bench-out``. Plots
need matplotlib and study 5 needs libigl (``pip install -e ".[bench]"``); without them the plots, or
study 5, are skipped with a note. ``summary.json`` in DIR holds every study's key numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Callable

from ._common import StudyResult

#: The studies in the order they run: (name, module).
STUDIES = (
    ("solver", "study_solver"),
    ("timestep", "study_timestep"),
    ("pipeline", "study_pipeline"),
    ("thesis", "study_thesis"),
    ("libigl", "study_libigl"),
    ("transfer", "study_transfer"),
    ("speed", "study_speed"),
    ("lattice", "study_lattice"),
)
DEFAULT_OUT = Path("bench-out")


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "item"):  # numpy scalars
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def run_suite(quick: bool = False, out: Path | None = DEFAULT_OUT, only=None) -> dict[str, StudyResult]:
    """Run the studies (``only``: a subset of names), print their tables, write their files to ``out``."""
    import importlib

    names = [n for n, _ in STUDIES]
    unknown = sorted(set(only or ()) - set(names))
    if unknown:
        raise SystemExit(f"benchmarks: unknown study {unknown}; expected some of {names}")
    results: dict[str, StudyResult] = {}
    start = time.perf_counter()
    for name, module in STUDIES:
        if only and name not in only:
            continue
        mod = importlib.import_module(f"benchmarks.{module}")
        t0 = time.perf_counter()
        print(f"\n=== {name} ({'quick' if quick else 'full'}) " + "=" * 60, flush=True)
        res = mod.run(quick=quick, out=out)
        res.seconds = time.perf_counter() - t0
        for note in res.notes:
            print(f"  note: {note}")
        if res.skipped:
            print(f"  skipped: {res.skipped}")
        print(f"  [{name}: {res.seconds:.1f} s]", flush=True)
        results[name] = res
    wall = time.perf_counter() - start
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        summary = {"quick": quick, "wall_seconds": wall,
                   "studies": {n: {"title": r.title, "seconds": r.seconds, "skipped": r.skipped, "notes": r.notes,
                                   "key": r.key, "files": [p.name for p in r.files]} for n, r in results.items()}}
        (out / "summary.json").write_text(json.dumps(_jsonable(summary), indent=1))
    print(f"\nbenchmarks: {len(results)} studies in {wall:.1f} s" + (f", files in {out}/" if out else ""))
    return results


def _parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=description)
    p.add_argument("--quick", action="store_true", help="small sizes: under two minutes (as in the tests)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    return p


def main(argv=None) -> int:
    p = _parser(__doc__.splitlines()[0])
    p.add_argument("--only", nargs="+", metavar="NAME", help=f"run only these: {', '.join(n for n, _ in STUDIES)}")
    args = p.parse_args(argv)
    run_suite(args.quick, args.out, args.only)
    return 0


def main_one(run: Callable[..., StudyResult], argv=None) -> int:
    """Command line of a single study module (``python -m benchmarks.study_solver [--quick]``)."""
    args = _parser("one study of the benchmark suite").parse_args(argv)
    res = run(quick=args.quick, out=args.out)
    for note in res.notes:
        print(f"  note: {note}")
    if res.skipped:
        print(f"  skipped: {res.skipped}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
