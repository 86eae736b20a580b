"""Stress: the solver and scenes at the far ends of every parameter (benchmarks.stress_sweep).

The quick subset runs with the suite (well under a minute); the full sweep is marked ``slow`` and runs
with ``python -m pytest -m slow`` (or ``python -m benchmarks.stress_sweep --out FILE.csv``). Every
case must stay finite, keep the energy law of its scheme and settle onto the static solution (see the
sweep's docstring for the checks and their tolerances). Each run writes its table as CSV.
"""

import csv
import re
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks import stress_sweep as sweep
from solver import Coefficients, SolverError, Stepper
from solver.stepper import SCHEMES

ROOT = Path(__file__).resolve().parents[1]

QUICK = sweep.all_cases(full=False)
FULL = sweep.all_cases(full=True)


def case_id(case):
    return f"{case.kind}-{case.scheme}-{case.name}".replace(" ", "_")


#: Outcomes already computed in this session, by (mode, index): the table tests reuse them.
_DONE = {}


def outcome_of(mode, index):
    cases = QUICK if mode == "quick" else FULL
    if (mode, index) not in _DONE:
        _DONE[mode, index] = sweep.run_case(cases[index], mode)
    return _DONE[mode, index]


#: What a quick scene case must warn (ProxygridWarning, each once), by its name; every other case warns nothing.
EXPECTED_WARNINGS = {
    "dt=1e-05": r"ProxygridWarning: dt=1e-05: 4167 substeps a frame at fps=24 ",
    "magnitude=1e+09": r"ProxygridWarning: forces\[0\]: the peak displacement [\d.e+]+ exceeds the deformation radius "
                       r"0.7 .*: an unphysical dent",
    "slopes=(10.0, -10.0, 10.0, -10.0)": r"ProxygridWarning: forces\[0\]: the peak displacement 0\.\d+ exceeds the "
                                         r"deformation radius 0.7 .*: an unphysical dent",
}


@pytest.mark.parametrize("index", range(len(QUICK)), ids=[case_id(c) for c in QUICK])
def test_quick_case(index):
    outcome = outcome_of("quick", index)
    assert outcome.finite, outcome.failures
    assert outcome.ok, outcome.failures
    case = QUICK[index]
    expected = EXPECTED_WARNINGS.get(case.name) if case.kind == "scene" else None
    if expected is None:
        assert outcome.warned == []
    else:
        assert len(outcome.warned) == 1 and re.match(expected, outcome.warned[0]), outcome.warned


def test_quick_sweep_writes_a_row_for_every_case(tmp_path):
    outcomes = [outcome_of("quick", i) for i in range(len(QUICK))]
    path = sweep.write_csv(tmp_path / "stress.csv", outcomes)
    with path.open() as table:
        rows = list(csv.DictReader(table))
    assert len(rows) == len(QUICK)
    assert tuple(rows[0]) == sweep.COLUMNS
    assert all(r["ok"] == "True" and r["finite"] == "True" for r in rows), [r for r in rows if r["ok"] != "True"]
    # the sweep reaches every end it promises
    stepper = [c for c in QUICK if c.kind == "stepper"]
    assert min(c.dt for c in stepper) == 1e-5 and max(c.dt for c in stepper) == 1.0
    assert {0.0, 1e9} <= {c.magnitude for c in stepper}
    assert {0.0, 1e6} <= {c.density for c in stepper} and {0.0, 1e6} <= {c.damping for c in stepper}
    assert {1e-6, 1e6} <= {c.b for c in stepper} and {1e-6, 1e6} <= {c.d for c in stepper}
    assert {(3, 3), (3, 65), (65, 17)} <= {c.shape for c in stepper}
    assert max(max(abs(s) for s in c.slopes) for c in stepper) == 10.0
    near_limit = [c for c in stepper if c.c < 0 and c.c / (-2 * (c.b * c.d) ** 0.5) > 1 - 1e-5]
    assert near_limit
    scenes = [c for c in QUICK if c.kind == "scene"]
    assert {1e-5, 1.0} <= {c.dt for c in scenes}
    # the energy and settling checks actually ran, not only their fallbacks
    checks = {r["energy_check"] for r in rows} | {r["settle_check"].split(" (")[0] for r in rows}
    assert {"never grows", "holds", "settles", "fixed point", "at rest"} <= checks


def test_the_sweep_script_writes_the_table_where_asked(tmp_path):
    out = tmp_path / "sub" / "table.csv"
    out.parent.mkdir()
    result = subprocess.run([sys.executable, "-m", "benchmarks.stress_sweep", "--quick", "--quiet", "--out", str(out)],
                            cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"{len(QUICK)} cases, 0 failed" in result.stdout
    with out.open() as table:
        assert len(list(csv.DictReader(table))) == len(QUICK)


def test_there_is_no_explicit_scheme_to_limit():
    """Both schemes are implicit and unconditionally stable, so no dt is refused; an explicit scheme
    added later must refuse a dt above its stability limit and say the limit (docs/solver.md, Stress tests)."""
    assert set(SCHEMES) == {"euler", "newmark", "generalized-alpha"}
    with pytest.raises(SolverError, match="scheme='explicit'"):
        Stepper((9, 9), 0.1, Coefficients(), dt=1.0, scheme="explicit")
    for scheme in SCHEMES:  # a dt far above any explicit limit (about h^2 sqrt(rho / b) / 4) is fine
        Stepper((9, 9), 0.1, Coefficients(), dt=1e3, scheme=scheme).step(None, 1)


def test_the_energy_tolerance_follows_the_conditioning():
    energy_tol, settle_tol = sweep.tolerances(1.0, 1.0)
    assert energy_tol < 1e-11 and settle_tol == pytest.approx(sweep.SETTLE_FLOOR)
    assert sweep.tolerances(1e12, 1e12)[0] > 1e-3  # an ill-conditioned system is allowed its round-off


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(FULL)), ids=[case_id(c) for c in FULL])
def test_full_case(index):
    outcome = outcome_of("full", index)
    assert outcome.ok, outcome.failures


@pytest.mark.slow
def test_full_sweep_table(tmp_path):
    outcomes = [outcome_of("full", i) for i in range(len(FULL))]
    path = sweep.write_csv(tmp_path / "stress-full.csv", outcomes)
    with path.open() as table:
        rows = list(csv.DictReader(table))
    assert len(rows) == len(FULL)
    assert all(r["ok"] == "True" for r in rows), [r["name"] for r in rows if r["ok"] != "True"]
