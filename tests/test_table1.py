"""The paper's Table 1: its own idealization (case I calibrated, case II predicted, the
targets of the report), the calibration reproducing the defaults, the calibration with a
physically bounded hoist start; the physical lifts (case 1 tight, case 3 slack),
step-size convergence and lift-off without NaN."""
import dataclasses

import numpy as np
import pytest

from truck_crane.api import run_scenario
from crane_report.table1 import TARGETS_II, paper_targets
from truck_crane.calibration import (BOUNDED_FORCE_MAX, BOUNDED_SPEED_MAX, PAPER_CASE1, START_GRID, bounded_case,
                                     calibrate, calibrate_bounded, hook_load, stiffness_overrides)
from truck_crane.parameters import PARAMETERS
from truck_crane.scenarios import PAPER_HOIST_SPEED, overload_liftoff, paper_case, table1_case
from truck_crane.signals import OUTPUTS


@pytest.fixture(scope="module")
def table1():
    return {c: run_scenario(table1_case(c)) for c in (1, 2, 3)}


@pytest.fixture(scope="module")
def targets():
    return paper_targets({"I": run_scenario(paper_case(1)), "II": run_scenario(paper_case(2))})


def test_paper_case1_calibrated_within_10_percent(targets):
    case1 = {k: t for k, t in targets.items() if k.endswith("case I")}
    assert len(case1) == 4
    for k, t in case1.items():
        assert t["role"] == "calibrated" and abs(t["error"]) <= 0.10, (k, t)


# With the boom over the side (the paper's slew 0) every case II prediction meets its
# target; measured (validation.md section 1.1): q8 max -13.0 %, q8 max ratio -13.8 %,
# q8 amplitude ratio -14.5 %, q14 max ratio +19.8 %, q14 amplitude ratio +23.2 %, boom
# length over deflection +14.98 % (at the edge of its 15 %).
@pytest.mark.parametrize("key", [k for k, _, _ in TARGETS_II])
def test_paper_case2_prediction_within_its_target(targets, key):
    t = targets[key]
    assert t["role"] == "predicted"
    assert abs(t["error"]) <= t["tolerance"], t


def test_calibration_reproduces_the_defaults():
    """python -m truck_crane.calibration, started 10 % off, returns the shipped values."""
    ei, c14 = PARAMETERS["boom.EI_vertical"].value, PARAMETERS["bearing.stiffness"].value
    fit = calibrate(start=(1.1 * ei, 0.9 * c14, 0.9 * PAPER_HOIST_SPEED), log=lambda *a: None)
    assert fit["boom.EI_vertical"] == pytest.approx(ei, rel=0.01)
    assert fit["bearing.stiffness"] == pytest.approx(c14, rel=0.01)
    assert fit["hoist_speed"] == pytest.approx(PAPER_HOIST_SPEED, rel=0.01)
    assert 0.1 <= fit["hoist_speed"] <= 1.0
    assert set(fit["residuals"]) == set(PAPER_CASE1)
    assert PARAMETERS["boom.EI_horizontal"].value == pytest.approx(2 * ei, rel=1e-3)


def test_the_paper_step_puts_several_hook_loads_into_the_rope():
    """The calibrated start is an idealization: at t = 0 the rigid rope carries more than
    3 times the hook load (measured 3.84), settling to about 1.4 after 50 ms."""
    r = run_scenario(paper_case(1, duration=0.5))
    w = hook_load(paper_case(1).parameters)
    assert r["rope.force"][0] > 3.0 * w
    assert r["rope.force"][r["time"] > 0.05].max() < 1.6 * w


@pytest.fixture(scope="module")
def bounded():
    return calibrate_bounded(log=lambda *a: None)


def test_bounded_calibration_keeps_its_bounds(bounded):
    """Hook speed at most 0.4 m/s; the rope force, read on a fine grid over the whole
    start, at most 1.5 x the hook load (the fit ends on both bounds)."""
    assert bounded["hoist_speed"] <= BOUNDED_SPEED_MAX + 1e-9
    sc = bounded_case(1, bounded["hoist_speed"], bounded["hoist.max_accel"],
                      **stiffness_overrides(bounded["boom.EI_vertical"], bounded["bearing.stiffness"]))
    fine = run_scenario(dataclasses.replace(sc, duration=1.0, output_interval=START_GRID))
    peak = fine["rope.force"].max() / hook_load(sc.parameters)
    assert peak <= BOUNDED_FORCE_MAX * 1.002, peak
    assert peak > 0.98 * BOUNDED_FORCE_MAX and bounded["hoist_speed"] > 0.99 * BOUNDED_SPEED_MAX


def test_a_physical_start_cannot_meet_case1_but_fixes_the_stiffnesses(bounded):
    """What the report states: with the bounded start case I misses by more than 10 %
    (measured -17 %, +11 %, -22 %, +13 %), and its stiffnesses lie within 20 % of the
    shipped step fit's (measured 7 % and 14 %)."""
    assert max(abs(r) for r in bounded["residuals"].values()) > 0.10
    assert bounded["boom.EI_vertical"] == pytest.approx(PARAMETERS["boom.EI_vertical"].value, rel=0.2)
    assert bounded["bearing.stiffness"] == pytest.approx(PARAMETERS["bearing.stiffness"].value, rel=0.2)


def test_slack_rope_lift_loads_the_crane_more_than_the_tight_one(table1):
    """Prediction (not fitted): case 3 (slack) maxima exceed case 1 (tight) ones."""
    for name in ("q[7]", "q[8]", "q[14]", "rope.force"):
        assert table1[3][name].max() > table1[1][name].max()
    w = (3000 + 150) * 9.81
    phi = table1[3]["rope.force"].max() / w
    assert 1.05 < phi < 1.6          # EN 13001-2 range for hoisting classes HC1..HC4 at 0.25 m/s


@pytest.mark.parametrize("case", [1, 2, 3])
def test_peaks_converge_in_the_sub_step(case, table1):
    """Halving the sub-step changes the peak of every output by less than 0.5 %."""
    fine = run_scenario(table1_case(case, **{"solver.max_step": 0.001}))
    coarse = table1[case]
    for s in OUTPUTS:
        a, b = np.abs(coarse[s.name]), np.abs(fine[s.name])
        scale = max(a.max(), b.max())
        if s.type == "Boolean" or scale == 0.0 or s.name.startswith("energy"):
            continue
        # scale by the output's own range, so near-zero signals are judged by their size
        assert abs(a.max() - b.max()) <= 0.005 * scale, (s.name, a.max(), b.max())


def test_overload_lifts_off_a_support_and_keeps_integrating():
    r = run_scenario(overload_liftoff())
    lifted = [r[f"S{i}.lifted"].max() for i in range(4)]
    assert max(lifted) == 1.0
    assert r["stability.min_support_force"].min() == 0.0
    assert np.all(np.isfinite(r.view(float)))
