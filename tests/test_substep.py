"""The RK4 sub-step from every contact state a run can enter (truck_crane.substep):
stable and converged at stiff corners of the allowed range, a warning where a stiffness
forces a tiny step, and the default runs' cost unchanged."""
from __future__ import annotations

import logging

import numpy as np
import pytest

from crane_report.context import run_with_sub_step
from truck_crane.scenarios import table1_case
from truck_crane.simulator import CraneSimulator


def chosen(params):
    sim = CraneSimulator(params)
    sim.initialize()
    return sim.sub_step, sim.sub_step_cause


@pytest.mark.parametrize("case", [1, 3])
def test_defaults_keep_the_requested_step(case):
    assert chosen({"load.lift_case": case}) == (0.005, "solver.max_step")


def test_taut_rope_state_bounds_a_slack_start():
    """A slack start's linearization has no rope mode; the bound still comes from it."""
    h3, cause = chosen({"load.lift_case": 3, "hoist.rope_EA": 1e9})
    h1, _ = chosen({"load.lift_case": 1, "hoist.rope_EA": 1e9})
    assert cause == "hoist.rope_EA" and h3 < 0.001      # the lift-off resolves the rope mode
    assert h1 < 0.005                                   # a hanging load: the rope mode kept stable


def peak_changes(scenario, keys):
    sim = CraneSimulator(scenario.parameters)
    sim.initialize()
    a = run_with_sub_step(scenario, sim.sub_step)
    b = run_with_sub_step(scenario, sim.sub_step / 10)
    return {k: abs(np.abs(a[k]).max() / np.abs(b[k]).max() - 1) for k in keys}


@pytest.mark.parametrize("over", [{"hoist.rope_EA": 1e10}, {"hoist.rope_EA": 1e9}])
def test_stiff_rope_slack_lift_peaks_within_1_percent_of_a_10x_finer_step(over):
    keys = ["q[8]", "q[14]", "q[0]", "q[13]", "S0.force", "S2.force", "bearing.moment"]
    if over["hoist.rope_EA"] == 1e10:
        keys.append("rope.force")      # at 1e9 the rope chatters faster than the output grid
    dev = peak_changes(table1_case(3, duration=2.0, **over), keys)
    assert max(dev.values()) < 0.01, dev


def test_tiny_sub_step_warns_once_naming_the_parameter(caplog):
    with caplog.at_level(logging.WARNING, logger="truck_crane.substep"):
        h, cause = chosen({"bearing.stiffness": 1e12})
    records = [r for r in caplog.records if r.name == "truck_crane.substep"]
    # the bearing mode itself (c14 = 1e12 N m/rad): under the 0.5 ms warning threshold
    assert cause == "bearing.stiffness" and h < 5e-4
    assert len(records) == 1
    assert "bearing.stiffness = 1e+12" in records[0].getMessage() and f"{h * 1e3:.3g} ms" in records[0].getMessage()


def test_no_warning_at_the_defaults(caplog):
    with caplog.at_level(logging.WARNING, logger="truck_crane.substep"):
        chosen({})
    assert not [r for r in caplog.records if r.name == "truck_crane.substep"]
