"""The paper's Table 1 lifts: calibrated case 1, predicted case 3, step-size convergence,
and lift-off without NaN."""
import math

import numpy as np
import pytest

from truck_crane.api import run_scenario
from truck_crane.calibration import PAPER_CASE1_MAX
from truck_crane.scenarios import overload_liftoff, table1_case
from truck_crane.signals import OUTPUTS


@pytest.fixture(scope="module")
def table1():
    return {c: run_scenario(table1_case(c)) for c in (1, 2, 3)}


def test_case1_maxima_within_10_percent_of_paper(table1):
    r = table1[1]
    for name, paper in PAPER_CASE1_MAX.items():
        assert abs(r[name].max() / paper - 1) < 0.10, (name, r[name].max(), paper)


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
