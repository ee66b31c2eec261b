"""The RK4 sub-step from every contact state a run can enter (truck_crane.substep):
stable and converged at stiff corners of the allowed range, a warning where a stiffness
forces a tiny step, and the default runs' cost unchanged."""
from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest

from crane_report.context import run_with_sub_step
from crane_report.convergence import on_sub_step_grid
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
    assert h1 < 0.002                                   # a hanging load: resolved too


def peak_changes(scenario, keys):
    # peaks read at every sub-step (both runs at the same points): a stiff rope chatters
    # at 50-150 Hz, which a 10 ms output grid samples at a phase the sub-step moves
    sim = CraneSimulator(scenario.parameters)
    sim.initialize()
    scenario = on_sub_step_grid(scenario, sim.sub_step)
    a = run_with_sub_step(scenario, sim.sub_step)
    b = run_with_sub_step(scenario, sim.sub_step / 10)
    return {k: abs(np.abs(a[k]).max() / np.abs(b[k]).max() - 1) for k in keys}


@pytest.mark.parametrize("case, over", [(3, {"hoist.rope_EA": 1e10}), (3, {"hoist.rope_EA": 1e9}),
                                        (1, {"hoist.rope_EA": 1e9})])
def test_stiff_rope_lift_peaks_within_1_percent_of_a_10x_finer_step(case, over):
    keys = ["q[8]", "q[14]", "q[0]", "q[13]", "S0.force", "S2.force", "bearing.moment", "rope.force"]
    dev = peak_changes(table1_case(case, duration=2.0, **over), keys)
    assert max(dev.values()) < 0.01, dev


def test_stiff_boom_under_the_impact_load_peaks_within_1_percent_of_a_10x_finer_step():
    """Paper case II releases the load at the boom tip at t = 0: with EI = 1e12 N m^2 it
    rings a boom mode of some 400 Hz, resolved, not only kept stable."""
    from truck_crane.scenarios import paper_case
    sc = paper_case(2, **{"boom.EI_vertical": 1e12, "boom.EI_horizontal": 1e12})
    sc = dataclasses.replace(sc, duration=0.3)
    keys = ["q[8]", "q[14]", "q[0]", "S0.force", "S2.force", "bearing.moment", "rope.force"]
    dev = peak_changes(sc, keys)
    assert max(dev.values()) < 0.01, dev


def test_a_coarse_output_grid_misses_the_stiff_rope_peak():
    """Why the peaks are read on a fine grid: with EA = 1e9 N the slack lift's rope
    force peaks between the samples of the 10 ms grid."""
    sc = table1_case(3, duration=1.2, **{"hoist.rope_EA": 1e9})
    sim = CraneSimulator(sc.parameters)
    sim.initialize()
    coarse = np.abs(run_with_sub_step(sc, sim.sub_step)["rope.force"]).max()
    fine = np.abs(run_with_sub_step(on_sub_step_grid(sc, sim.sub_step), sim.sub_step)["rope.force"]).max()
    assert fine > 1.2 * coarse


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
