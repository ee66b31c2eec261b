"""Calibration on the paper's Table 1, case I, read as the paper computed it.

Fitted: the boom's bending stiffness in the luffing plane (``boom.EI_vertical``), the
tilt stiffness of the slewing bearing (``bearing.stiffness``, c14) and the hoist speed
of the paper's run (not stated in the paper; kept within 0.1-1.0 m/s). Targets: the
maximum and minimum of q8 (from the unloaded boom, ``boom.dip_vertical_paper``) and of
q14 in case I (``truck_crane.scenarios.paper_case(1)``: rigid rope, load hanging,
winch started as a velocity step). Four numbers, three parameters, least squares.
``boom.EI_horizontal`` follows as twice the fitted vertical value (its stated basis).
Nothing else is tuned; case II (the impact load) is then a prediction.

Run ``python -m truck_crane.calibration`` to reproduce; it prints the fitted values
and the residuals, which are then written into data/ad16.toml (EI_v, EI_h, c14) and
scenarios.PAPER_HOIST_SPEED by hand.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from .api import run_scenario
from .scenarios import PAPER_HOIST_SPEED, paper_case

# Paper, Table 1, case I (mQ(t=0) = 3 t): q8 [rad] from the unloaded boom, q14 [rad]
PAPER_CASE1 = {("q8", "max"): 0.01524, ("q8", "min"): 0.00677,
               ("q14", "max"): math.radians(0.87138), ("q14", "min"): math.radians(0.33651)}
FITTED = ("boom.EI_vertical", "bearing.stiffness", "hoist_speed")
EI_HORIZONTAL_OVER_VERTICAL = 2.0        # box section wider than deep
SPEED_RANGE = (0.1, 1.0)                 # m/s, physically possible hoist speeds


def case_extremes(result) -> dict:
    """{(coordinate, max|min): value} of a paper run: q8 from the unloaded boom, q14."""
    q8, q14 = result["boom.dip_vertical_paper"], result["q[14]"]
    return {("q8", "max"): float(q8.max()), ("q8", "min"): float(q8.min()),
            ("q14", "max"): float(q14.max()), ("q14", "min"): float(q14.min())}


def stiffness_overrides(ei_v: float, c14: float) -> dict:
    return {"boom.EI_vertical": ei_v, "boom.EI_horizontal": EI_HORIZONTAL_OVER_VERTICAL * ei_v,
            "bearing.stiffness": c14}


def case1_extremes(ei_v: float, c14: float, speed: float, backend: str = "auto", base=None) -> dict:
    over = dict(base or {}, **stiffness_overrides(ei_v, c14))
    res = run_scenario(paper_case(1, speed, **over), backend=backend)
    return case_extremes(res)


def calibrate(start=None, backend: str = "auto", log=print, base=None) -> dict:
    """Least-squares fit of EI_v, c14 and the hoist speed on the four case-I extremes
    (``base``: other parameter overrides held fixed during the fit).

    Returns {"boom.EI_vertical", "bearing.stiffness", "hoist_speed", "residuals"}.
    """
    from .parameters import default_parameters
    d = default_parameters()
    x0 = start or (d["boom.EI_vertical"], d["bearing.stiffness"], PAPER_HOIST_SPEED)
    # unknowns y = 1 + log(x / x0): steps of diff_step are 1 % changes of each value
    ref = np.log(x0)
    lo = 1 + np.log([1e7, 1e6, SPEED_RANGE[0]]) - ref
    hi = 1 + np.log([1e9, 1e9, SPEED_RANGE[1]]) - ref

    def values(y):
        return np.exp(np.asarray(y) - 1 + ref)

    def residual(y):
        ei_v, c14, speed = values(y)
        m = case1_extremes(ei_v, c14, speed, backend, base)
        r = np.array([m[k] / PAPER_CASE1[k] - 1.0 for k in PAPER_CASE1])
        log(f"EI_v {ei_v:.4g}  c14 {c14:.4g}  v {speed:.4f}  residuals {np.round(r, 4)}")
        return r

    sol = least_squares(residual, np.ones(3), bounds=(lo, hi), diff_step=0.01, xtol=1e-6, ftol=1e-8)
    ei_v, c14, speed = values(sol.x)
    return {"boom.EI_vertical": float(ei_v), "bearing.stiffness": float(c14), "hoist_speed": float(speed),
            "residuals": dict(zip(PAPER_CASE1, map(float, sol.fun)))}


if __name__ == "__main__":
    fit = calibrate()
    print("fitted:", {k: v for k, v in fit.items() if k != "residuals"})
    print("case I residuals (model/paper - 1):", {f"{a} {b}": f"{r:+.4f}" for (a, b), r in fit["residuals"].items()})
