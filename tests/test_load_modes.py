"""The impact load of paper case II mode by mode (truck_crane.load_modes): the modal
parts add up to the static deflection, and the sum of the modal step responses
predicts the simulated impact-load peaks (linear theory against time integration)."""
import math

import numpy as np
import pytest

from truck_crane.api import run_scenario
from truck_crane.load_modes import impact_load_modes, linear_impact_response, modal_parts, step_response
from truck_crane.scenarios import paper_case


@pytest.fixture(scope="module")
def modes():
    return impact_load_modes(paper_case(2).parameters)


def test_modal_parts_add_up_to_the_static_deflection(modes):
    c = list(modes["coords"])
    for k in (c.index(8), c.index(14)):
        assert modes["static"][k] > 0
        assert modes["share"][k].sum() == pytest.approx(1.0, abs=1e-6)


def test_step_response_of_one_mode_peaks_at_half_a_period():
    w, z = 2 * math.pi, 0.02
    t = np.linspace(0, 1.0, 100001)
    y = step_response(w, z, t)
    assert t[y.argmax()] == pytest.approx(0.5 / math.sqrt(1 - z * z), abs=1e-4)
    assert y.max() == pytest.approx(1 + math.exp(-z * math.pi / math.sqrt(1 - z * z)), rel=1e-6)


def test_modal_step_responses_predict_the_simulated_impact_load(modes):
    """Case II with the hoist at rest (the load's weight alone): peaks of q8 from the
    unloaded boom and of q14 within 1.5 % of the modal sum's, and the run taken apart
    at its q8 peak adds back up to it."""
    run = run_scenario(paper_case(2, 0.0, duration=2.0))
    c = list(modes["coords"])
    i8, i14 = c.index(8), c.index(14)
    t = np.arange(0.0, 2.0 + 1e-9, 0.001)
    y = linear_impact_response(modes, t)
    q8 = run["boom.dip_vertical_paper"]
    assert q8.max() == pytest.approx(y[:, i8].max(), rel=0.015)
    assert run["q[14]"].max() - modes["unloaded"][14] == pytest.approx(y[:, i14].max(), rel=0.015)
    k = int(q8.argmax())
    assert modal_parts(modes, run, 8, k).sum() * modes["static"][i8] == pytest.approx(q8[k], rel=1e-3)
