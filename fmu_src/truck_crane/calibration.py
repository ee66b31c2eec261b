"""Calibration of the poorly known stiffnesses on Table 1 case 1 (crane-model.md s. 7).

Fitted: boom EI in the luffing plane (q8 max), bearing tilt stiffness c14 (q14 max) and
the lateral fleet offset of the hoist lead line (q7 max). Nothing else is tuned; case
3 is then a prediction. Run ``python -m truck_crane.calibration`` to reproduce; it
prints the fitted values, which are then written into data/ad16.toml by hand.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from .api import run_scenario
from .scenarios import table1_case

# Paper, Table 1, case I (m_Q(t=0) = 3 t): maxima of q7 [rad], q8 [rad], q14 [deg]
PAPER_CASE1_MAX = {"q[7]": 0.00011, "q[8]": 0.01524, "q[14]": math.radians(0.87138)}
FITTED = ("hoist.drum_y", "boom.EI_vertical", "bearing.stiffness")


def case1_maxima(overrides: dict | None = None, duration: float = 8.0, backend: str = "auto") -> dict:
    res = run_scenario(table1_case(1, duration=duration, **(overrides or {})), backend=backend)
    return {k: float(res[k].max()) for k in PAPER_CASE1_MAX}


def calibrate(start: dict | None = None, duration: float = 8.0, backend: str = "auto") -> dict:
    """Least-squares fit of FITTED so that the case-1 maxima match the paper."""
    from .parameters import default_parameters
    x0 = np.log([(start or default_parameters())[n] for n in FITTED])

    def residual(logx):
        over = dict(zip(FITTED, np.exp(logx)))
        m = case1_maxima(over, duration, backend)
        r = np.array([m[k] / PAPER_CASE1_MAX[k] - 1.0 for k in PAPER_CASE1_MAX])
        print({k: f"{v:.5g}" for k, v in over.items()}, "residual", np.round(r, 4), flush=True)
        return r

    sol = least_squares(residual, x0, diff_step=0.02, xtol=1e-4, ftol=1e-4)
    return dict(zip(FITTED, np.exp(sol.x)))


if __name__ == "__main__":
    print(calibrate())
