"""Order in time through a Scene (issue 28, item 4; DESIGN.md "Time": loads at each substep's own time).

The study's sheet made smaller (``benchmarks/study_time_order.py``, a random sheet of 1,500 points, a 17 x 17
grid, density 6, no damping), every run against the exact solution in time of the same grid under the load
as keyed (modal), the error the largest over the moved vertices and frames 2 to 12 over the peak. Before
loads were sampled at the substep times, a keyed load was held over each frame's substeps: a staircase
whose error against the keyed load stays at 0.16 ("stepped") and 0.13 ("smooth") of the peak at every dt
on this sheet. (A load already on at start_frame jumps at t = 0, which no scheme resolves at these dt:
the study's "on at start"; it is not asserted here.)
"""

import numpy as np
import pytest

from benchmarks.study_time_order import LOADS, Setup, Sheet, error, order_rows

DTS = (1 / 120, 1 / 240, 1 / 480, 1 / 960)
FINE = (1 / 480, 1 / 960, 1 / 1920, 1 / 3840, 1 / 7680)
SECOND = ("newmark", "generalized-alpha")


@pytest.fixture(scope="module")
def sheet():
    return Sheet(Setup(n_points=1500, resolution=17))


@pytest.fixture(scope="module")
def table(sheet):
    rows = order_rows(sheet, ("stepped", "smooth"), dts=DTS)
    for r in rows:
        print(r["load"], r["scheme"], np.round(r["errors"], 8), "orders", np.round(r["orders"], 2),
              f"fit {r['fit']:.2f}")
    return {(r["load"], r["scheme"]): r for r in rows}


@pytest.mark.parametrize("scheme", SECOND)
def test_a_smooth_load_is_second_order(table, scheme):
    """The smoothstep over six frames: every order over 1/120 .. 1/960 at least 1.8 (measured 1.98 to 2.03)."""
    r = table["smooth", scheme]
    assert r["min_order"] >= 1.8, r
    assert r["errors"][-1] < 1e-4


@pytest.mark.parametrize("scheme", SECOND)
def test_a_stepped_load_is_second_order(sheet, table, scheme):
    """Keyed 0 and then full a frame later (its kinks excite the grid's fast modes, whose phase error
    saturates before dt resolves them): fitted order over 1/120 .. 1/960 at least 1.7 (measured 1.75 to
    1.79), every order from 1/480 on at least 1.8 and below 1e-5 of the peak at 1/7680 (measured 1.83 to
    2.03; 1.8e-6 and 2.4e-6)."""
    assert table["stepped", scheme]["fit"] >= 1.7, table["stepped", scheme]
    (fine,) = order_rows(sheet, ("stepped",), schemes=(scheme,), dts=FINE)
    print(scheme, np.round(fine["errors"], 9), np.round(fine["orders"], 2))
    assert fine["min_order"] >= 1.8 and fine["errors"][-1] < 1e-5, fine


@pytest.mark.parametrize("load", ["stepped", "smooth"])
def test_backward_euler_is_first_order(table, load):
    """The measurement sees the order: backward Euler fits 0.91 and 0.95."""
    assert 0.8 <= table[load, "euler"]["fit"] <= 1.15, table[load, "euler"]


@pytest.mark.parametrize("scheme", SECOND)
def test_the_scene_samples_the_load_at_every_substep(sheet, scheme):
    """The Scene is the bare stepper on its grid marched under the load at each substep's own time, bit
    for bit; the load held over each frame instead (the rule before) is 0.16 of the peak off the keyed
    load at 1/960 s, as at 1/120 s."""
    mag = LOADS["stepped"]
    assert error(sheet.scene_run(mag, scheme, 1 / 240), sheet.bare_run(mag, scheme, 1 / 240)) == 0.0
    held = error(sheet.bare_run(mag, scheme, 1 / 960, rule="held"), sheet.exact(mag))
    assert held > 0.1
