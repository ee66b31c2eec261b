"""The paper's Table 1: its own idealization (case I calibrated, case II predicted, the
targets of the report), the calibration reproducing the defaults; the physical lifts
(case 1 tight, case 3 slack), step-size convergence and lift-off without NaN."""
import math

import numpy as np
import pytest

from truck_crane.api import run_scenario
from crane_report.table1 import TARGETS_II, paper_targets
from truck_crane.calibration import PAPER_CASE1, calibrate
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


# Case II predictions that the model does not meet (measured -15.4 % and +25.6 % against
# tolerances of 15 % and 25 %, with the per-mode structural damping; validation.md
# section 1.1): strict, so a change that meets them shows.
UNMET = {"q8 amplitude ratio II/I", "q14 amplitude ratio II/I"}


@pytest.mark.parametrize("key", [
    pytest.param(k, marks=pytest.mark.xfail(strict=True, reason="predicted value outside the target; "
                                            "reported in validation.md")) if k in UNMET else k
    for k, _, _ in TARGETS_II])
def test_paper_case2_prediction_within_its_target(targets, key):
    t = targets[key]
    assert t["role"] == "predicted"
    assert abs(t["error"]) <= t["tolerance"], t


def test_paper_case2_misses_are_near_their_targets(targets):
    """The unmet predictions miss their tolerance by a few points, not by a different physics."""
    for k in UNMET:
        assert abs(targets[k]["error"]) < targets[k]["tolerance"] + 0.05, (k, targets[k])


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
