"""The static equilibrium's solver: Newton on the native evaluation, scipy as fallback.

Both solve the same equations; scipy's hybrid Powell method (the solver before Newton)
is the independent reference here. The physics of the equilibrium itself is tested in
test_statics.py (support loads against hand calculations).
"""
import logging

import numpy as np
import pytest

from truck_crane import statics
from truck_crane.model import CraneModel
from truck_crane.native import NativeStepper
from truck_crane.stability import SIDES, static_state


def solve(params, newton=True, monkeypatch=None):
    model = CraneModel(params, "native")
    stepper = NativeStepper(model)
    if not newton:
        monkeypatch.setattr(statics, "newton", lambda *a, **k: (None, "disabled in this test"))
    x, _ = statics.initial_state(model, stepper.evaluate)
    if monkeypatch:
        monkeypatch.undo()
    return x


@pytest.mark.parametrize("params", [
    {}, {"load.lift_case": 2}, {"load.lift_case": 3}, {"support.mode": 1, "load.mass": 1000.0},
    {"slew.angle_start": 2.0, "load.mass": 8000.0}, {"hoist.mode": 1}])
def test_newton_finds_the_root_scipy_finds(params, monkeypatch):
    x_newton = solve(params)
    x_scipy = solve(params, newton=False, monkeypatch=monkeypatch)
    assert np.allclose(x_newton, x_scipy, rtol=1e-9, atol=1e-12)


def test_fallback_is_scipy_and_is_logged(monkeypatch, caplog):
    with caplog.at_level(logging.INFO, logger="truck_crane.statics"):
        solve({}, newton=False, monkeypatch=monkeypatch)
    assert any("scipy.optimize.root fallback" in r.getMessage() and "disabled in this test" in r.getMessage()
               for r in caplog.records)


def test_near_the_tipping_load_the_standing_equilibrium_is_taken():
    """Slewed to 1.5 rad, 10.31 t stands (S0 and S2 pressed by about 0.009 mm; 10.32 t
    lifts them, with the calibrated EI_v 6.65e7 N m2, c14 2.29e7 N m/rad); a second equilibrium balanced on S1 and S3 exists there too, in which
    Newton's first full step lands from the even start."""
    _, x, _ = static_state({"slew.angle_start": 1.5, "load.mass": 10310.0})
    assert np.all(x[:4] > 0.0), x[:4]
    assert not any(x[a] <= 0 and x[b] <= 0 for a, b in SIDES)
