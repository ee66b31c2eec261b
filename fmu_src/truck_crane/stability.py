"""Static stability: working radius, support loads and the static tipping load.

The tipping load is the hook load (load.mass, hook block extra) at which the static
equilibrium of eq. 13, with unilateral supports and all elastic deformations, ceases
to exist or rests on two supports of one side only. Rated loads follow the
percentage-of-tipping rule (85 % on outriggers, 75 % on tyres; ASME B30.5 / EN 13000
practice).
"""
from __future__ import annotations

import math

import numpy as np

from .model import CraneModel
from .parameters import NO_GROUND
from .statics import EquilibriumError, initial_state

RATED_FRACTION = {0: 0.85, 1: 0.75}      # support.mode -> share of the tipping load
SIDES = ((0, 1), (2, 3), (0, 2), (1, 3))


def static_state(params: dict, backend: str = "auto"):
    """(model, x0, evaluate) of the static equilibrium with the load hanging free;
    ``evaluate`` is the native evaluation where the model has one (the same equations,
    about ten times faster: the tipping-load bisection solves some 15 equilibria)."""
    # the load hangs free: no ground under it, whatever the boom's deflection
    model = CraneModel(dict(params, **{"load.lift_case": 1, "load.ground_level": NO_GROUND}), backend)
    from .native import NativeStepper
    stepper = NativeStepper.for_model(model)
    evaluate = stepper.evaluate if stepper is not None else model.evaluate
    x, _ = initial_state(model, evaluate)
    return model, x, evaluate


def static_support_forces(params: dict, backend: str = "auto") -> np.ndarray:
    """Support loads S0..S3 [N] in static equilibrium with the load hanging."""
    _, x, evaluate = static_state(params, backend)
    _, d = evaluate(x, np.zeros(14), diagnostics=True)
    return d["support"].copy()


def working_radius(params: dict, backend: str = "auto") -> float:
    """Horizontal distance of the hanging load from the slewing axis [m]."""
    model, x, evaluate = static_state(params, backend)
    _, d = evaluate(x, np.zeros(14), diagnostics=True)
    axis = np.array([model.par["turntable.x"], 0.0])
    return float(np.hypot(*(d["r"][14, :2] - axis)))


def _stands(params: dict, mass: float, backend: str) -> bool:
    try:
        _, x, _ = static_state(dict(params, **{"load.mass": mass}), backend)
    except EquilibriumError:
        return False
    lifted = x[:4] <= 0.0
    return not any(lifted[a] and lifted[b] for a, b in SIDES)


def tipping_load(params: dict, backend: str = "auto", tol: float = 5.0, m_max: float = 40000.0) -> float:
    """Largest load mass [kg] the crane holds statically (bisection to ``tol`` kg)."""
    lo, hi = 0.0, m_max
    if not _stands(params, lo, backend):
        return 0.0
    if _stands(params, hi, backend):
        return math.inf
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _stands(params, mid, backend) else (lo, mid)
    return lo


def rated_load(params: dict, backend: str = "auto") -> float:
    """Rated load [kg] by the percentage-of-tipping rule for the support mode."""
    mode = int(params.get("support.mode", 0))
    return RATED_FRACTION[mode] * tipping_load(params, backend)
