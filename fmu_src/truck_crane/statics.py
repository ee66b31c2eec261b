"""Initial state from static equilibrium for the actual load state (paper eq. 13).

Solved by Newton's method with a backtracking line search on the model's evaluation
(the native one where there is one) and its Jacobian by forward differences: no scipy
on the FMU's start-up path. ``scipy.optimize.root`` (hybrid Powell, central-difference
Jacobian) stays as a fallback, imported and logged (level INFO) only when Newton does
not reach the residual tolerance, or when Newton's root rests on two supports of one
side (near the tipping load, where the standing equilibrium is wanted).
"""
from __future__ import annotations

import numpy as np

from .loggers import LazyLogger
from .model import ELASTIC, FORCE, I_LU, N_Q, N_X, CraneModel
from .parameters import NO_GROUND, ParameterError

log = LazyLogger(__name__)     # logging: imported at the first message

ELASTIC_COORDS = [0, 1, 2, 3, 4, 5, 6, 7, 8, 14]
#: an equilibrium is accepted when every force residual is below this share of the weight
RESIDUAL_TOL = 1e-8


class EquilibriumError(RuntimeError):
    """The static equations have no solution for these parameters (e.g. the crane tips)."""


def static_rope_length(model: CraneModel, q13: float, force: float) -> float:
    """Unstretched length l_u giving rope force ``force`` at tip-to-load length q13."""
    v = model.par
    n, ea, dead = model.falls, v["hoist.rope_EA"], v["hoist.dead_length"]
    # force (n l_u + dead) = n^2 EA (q13 - l_u), solved for l_u
    return (n * n * ea * q13 - force * dead) / (n * n * ea + force * n)


def unloaded_model(model: CraneModel) -> CraneModel:
    """The same crane with no load on its hook (the hook block hanging, no ground
    under it): the state from which the paper measures q8 and starts its case II."""
    v = dict(model.par, **{"load.mass": 0.0, "load.lift_case": 1, "load.ground_level": NO_GROUND})
    return CraneModel(v, backend=model.backend)


def unloaded_static_state(model: CraneModel) -> tuple[np.ndarray, np.ndarray]:
    """Static state x0 (and inputs) of ``model``'s crane without the load.

    The rope then carries the hook block's weight only: in lift case 4 the load hangs
    on it with zero force of its own and is released at t = 0 (the paper's "initial
    conditions defined for the value of the load weight mQ = 0 t", an impact load).
    The lead-line reference length does not depend on the load, so the elastic rope's
    unstretched length carries over unchanged.
    """
    helper = unloaded_model(model)
    from .native import NativeStepper
    stepper = NativeStepper.for_model(helper)
    return initial_state(helper, stepper.evaluate if stepper is not None else None)


def initial_state(model: CraneModel, evaluate=None) -> tuple[np.ndarray, np.ndarray]:
    """Static state x0 and the input vector it assumes (hoist force in force mode).

    Drive coordinates sit at their start parameters; the elastic coordinates (and the
    sway angles, or the rope length of a grounded load) solve the static equations.
    ``evaluate`` replaces ``model.evaluate`` (same signature and diagnostics), e.g. the
    native stepper's: the same equations, faster.
    """
    evaluate = evaluate or model.evaluate
    v = model.par
    case = int(v["load.lift_case"])
    if case == 4:
        return unloaded_static_state(model)
    g = v["environment.gravity"]
    x = np.zeros(N_X)
    q = x[:N_Q]
    q[11], q[12], q[15] = v["slew.angle_start"], v["luff.angle_start"], v["boom.length_start"]
    q[0:4] = model.weight / (4 * model.k_sup)
    u = np.zeros(14)
    if case == 1:
        q[13] = v["hoist.rope_length_start"]
        rope_force = model.m_hook_load * g
        unknown = ELASTIC_COORDS + [9, 10]
    else:
        rope_force = v["load.initial_rope_force"] if case == 2 else 0.0
        q[13] = v["hoist.rope_length_start"]          # any positive length: only the tip is used
        unknown = ELASTIC_COORDS + [13]
    unknown = np.array(unknown)     # an index array: a list is converted at every residual
    if model.hoist_mode == FORCE:
        u[6] = rope_force
    # A grounded load's unknown is not q13 but its contact force share
    # y = k_ground (load's compression) / weight: q13 then follows the boom tip, so the
    # tip's mm-scale moves during the iteration do not reach the contact law through a
    # stiffness of up to 1e11 N/m (they did: Newton and scipy stalled from 3e10 N/m on).
    k_ground = v["load.ground_stiffness"]

    def place_load(xv):
        if case in (2, 3):
            _, dv = evaluate(xv, u, diagnostics=True)      # the tip does not depend on q13
            xv[13] = dv["r"][13, 2] - model.ground_contact_z + xv[13] * model.weight / k_ground

    if case in (2, 3):
        # start inside the contact (static compression), away from the kink of the law
        x[13] = 1.5 * (model.m_hook_load * g - rope_force) / model.weight

    def set_rope(xv):
        place_load(xv)
        if model.hoist_mode == ELASTIC:
            # rope length the falls see: q13 plus the lead-line change per fall
            span = xv[13] + (model.lead_length(xv[:N_Q]) - model.lead_ref) / model.falls
            if case == 3:
                xv[I_LU] = span + v["hoist.initial_slack"]
            else:
                xv[I_LU] = static_rope_length(model, span, rope_force)

    def residual(y):
        xv = x.copy()
        xv[unknown] = y
        set_rope(xv)
        _, d = evaluate(xv, u, diagnostics=True)
        return (d["Q"] - d["h"])[unknown] / model.weight

    def jacobian(y, h=1e-7):
        # central differences with an absolute step: the unknowns are all small (mm, mrad)
        cols = []
        for i in range(len(y)):
            e = np.zeros_like(y)
            e[i] = h
            cols.append((residual(y + e) - residual(y - e)) / (2 * h))
        return np.array(cols).T

    # judged by the force residual (relative to the weight), not by a solver's status:
    # with stiffnesses of 1e13 the round-off floor of the coordinates is reached first
    y, why = newton(residual, x[unknown])
    if y is None:
        y = _scipy_root(residual, jacobian, x[unknown], why)
    elif _side_lifted(y[:4]):
        # Near the tipping load a second equilibrium exists, balanced on the two supports
        # of one side (unstable); from the even start Newton's full first step can land
        # in its basin. The standing one, if there is one, is the crane's: ask scipy's
        # bounded steps (what this solver found before Newton).
        other = _scipy_root(residual, jacobian, x[unknown], "a side lifted", required=False)
        if other is not None and not _side_lifted(other[:4]):
            y = other
    x[unknown] = y
    set_rope(x)
    if case == 1:
        _, d = evaluate(x, u, diagnostics=True)
        if d["r"][14, 2] < model.ground_contact_z:
            raise ParameterError("hoist.rope_length_start", v["hoist.rope_length_start"], 0.5,
                                 float(v["hoist.rope_length_start"] + d["r"][14, 2] - model.ground_contact_z),
                                 reason=None)
    return x, u


def newton(residual, y0, h: float = 1e-7, max_iter: int = 40, max_halvings: int = 20):
    """Root of ``residual`` by Newton steps with backtracking (Armijo) on |r|^2.

    The Jacobian by forward differences with the absolute step ``h`` (the unknowns are
    all small: mm, mrad), from the residual at hand: one evaluation per unknown.

    Goes on below :data:`RESIDUAL_TOL` while |r| still falls quadratically (by 1e3 and
    more per step): stops at the round-off floor. Returns ``(y, None)``, or
    ``(None, reason)`` if the tolerance was not reached (singular Jacobian, no
    descent, |r| stalling: as where no equilibrium exists, or iterations)."""
    y = np.array(y0, dtype=float)
    r = residual(y)
    f = float(r @ r)
    stalled = 0
    for _ in range(max_iter):
        if f == 0.0:
            return y, None
        J = np.empty((r.size, y.size))
        for i in range(y.size):
            e = y.copy()
            e[i] += h
            J[:, i] = (residual(e) - r) / h
        try:
            dy = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return (y, None) if _small(r) else (None, "singular Jacobian")
        t = 1.0
        for _ in range(2 if _small(r) else max_halvings):
            y_new = y + t * dy
            r_new = residual(y_new)
            f_new = float(r_new @ r_new)
            if f_new <= (1.0 - 1e-4 * t) * f:       # sufficient decrease (grad f . dy = -2f)
                break
            t *= 0.5
        else:                                       # no descent: the floor, or no root
            return (y, None) if _small(r) else (None, f"no descent at |r| = {np.sqrt(f):.3g}")
        y, r, f_old, f = y_new, r_new, f, f_new
        if _small(r):
            if f > 1e-6 * f_old:                    # no longer quadratic: round-off floor
                return y, None
        else:
            stalled = stalled + 1 if f > 0.96 * f_old else 0     # |r| down by < 2 %
            if stalled == 2:
                return None, f"stalled at |r| = {np.sqrt(f):.3g}"
    return (y, None) if _small(r) else (None, f"{max_iter} iterations, |r| = {np.sqrt(f):.3g}")


def _side_lifted(support) -> bool:
    """Two supports of one side (front, rear, left, right) off the ground."""
    off = np.asarray(support) <= 0.0
    return any(off[a] and off[b] for a, b in ((0, 1), (2, 3), (0, 2), (1, 3)))


def _small(r) -> bool:
    return bool(np.all(np.abs(r) <= RESIDUAL_TOL))


#: a deflection of an elastic coordinate (ELASTIC_COORDS order) beyond which the
#: statics' closest point is called soft: 0.1 m of a support or chassis beam, 0.1 rad
#: of the boom tip or the slewing bearing (the AD-16 crane's are mm and mrad)
SOFT_LIMIT = 0.1
#: what each elastic coordinate is, for the message (ELASTIC_COORDS order)
_DEFLECTIONS = ("support S0 is compressed {} m", "support S1 is compressed {} m",
                "support S2 is compressed {} m", "support S3 is compressed {} m",
                "the front chassis beam deflects {} m", "the rear chassis beam deflects {} m",
                "the longitudinal chassis beam deflects {} m", "the boom tip dips {} rad in the slewing plane",
                "the boom tip dips {} rad in the luffing plane", "the slewing bearing tilts {} rad")
_SIDE_NAMES = ("S0 and S1 (front)", "S2 and S3 (rear)", "S0 and S2 (left)", "S1 and S3 (right)")


def found_at(y) -> str:
    """What the statics found at the closest point a failed solve reached (``y``: its
    unknowns, the elastic coordinates first): a side of supports lifted off (the crane
    tips), else the largest deflection beyond :data:`SOFT_LIMIT` (too soft, not
    tipping), else neither. crane_statics.c's found_at says the same."""
    off = np.asarray(y[:4]) <= 0.0
    for (a, b), side in zip(((0, 1), (2, 3), (0, 2), (1, 3)), _SIDE_NAMES):
        if off[a] and off[b]:
            return f"at the solver's closest point supports {side} have lifted off: the crane tips"
    worst, most = -1, 1.0
    for i in range(len(ELASTIC_COORDS)):     # the first largest; a NaN never counts
        ratio = abs(float(y[i])) / SOFT_LIMIT
        if ratio > most:
            worst, most = i, ratio
    if worst >= 0:
        deflection = _DEFLECTIONS[worst].format(f"{abs(float(y[worst])):.2g}")
        return (f"at the solver's closest point no side of supports has lifted (it does not tip) and "
                f"{deflection}: the structure is too soft for this load")
    return "at the solver's closest point no side of supports has lifted and every deflection is small"


def _scipy_root(residual, jacobian, y0, why: str, required: bool = True):
    """The fallback: scipy's hybrid Powell method from the same start (logged). Its
    root; if it finds none, EquilibriumError (``required``) or None."""
    from scipy.optimize import root
    sol = root(residual, y0, jac=jacobian, method="hybr", options={"xtol": 1e-14})
    if not _small(residual(sol.x)):
        log.info("static equilibrium: Newton: %s; scipy.optimize.root: %s", why, sol.message)
        if not required:
            return None
        raise EquilibriumError(f"no static equilibrium found ({why}; {sol.message}); {found_at(sol.x)}")
    log.info("static equilibrium: Newton: %s; solved by the scipy.optimize.root fallback", why)
    return sol.x
