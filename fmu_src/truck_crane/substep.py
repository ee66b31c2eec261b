"""The RK4 sub-step: stable and accurate in every contact state a run can enter.

The linearization at t = 0 sees only the contacts active there. A run can later enter
others: the rope tightens (lift cases 2 and 3 start with the load on the ground), the
load touches the ground (a hanging load set down), the rope stiffens as the winch
reels in (k = n^2 EA / (n l_u + l_dead) grows as l_u shrinks). The bound is therefore
the smallest of

- 0.8 times RK4's stability limit over the linearized modes at the start;
- the same at the static state with the load hanging on the taut rope, if the run
  starts with it on the ground;
- the same for the hook load bouncing on the rope at the shortest rope the winch
  allows (the stiffest it gets) and on the ground contact;
- for a run that starts with the load on the ground, whose lift-off excites the rope
  and contact modes hard, a resolution bound h |lambda| <= RESOLUTION on them too.
  Modes that a run does not excite hard (chassis, supports) need stability only.

A stiffness inside its allowed range may still force a tiny sub-step (a beam EI of
1e13 N m^2 gives a mode in the MHz): then one warning names the parameter and the
sub-step.
"""
from __future__ import annotations

import math

import numpy as np

from .forces import rope_stiffness
from .linearize import first_order_matrix, rk4_step_limits
from .loggers import LazyLogger
from .model import ELASTIC, ROPE_MIN, CraneModel
from .parameters import NO_GROUND

log = LazyLogger(__name__)     # logging: imported at the first message

STABILITY_MARGIN = 0.8   # at 80 % of RK4's stability limit: room for contact changes
# h |lambda| of the modes a run excites hard (report, section 4): the rope and contact
# modes of a lift-off from the ground; the rope mode of a hanging load (the hoist start
# rings it); the boom and bearing modes under an impact load; peaks then within 1 % of
# a 10x finer step (read at every sub-step)
RESOLUTION = {"hoist.rope_EA": 0.35, "contact": 0.8, "rope_hanging": 0.5, "impact": 0.5}
TINY = 5e-4              # s: a sub-step below this is reported once, with its cause

# coordinate whose mode limits the step -> the parameters that set its stiffness
_COORD_PARAMETERS = {0: "support", 1: "support", 2: "support", 3: "support",
                     4: ("chassis.front_beam_EI",), 5: ("chassis.rear_beam_EI",),
                     6: ("chassis.long_beam_EI", "chassis.torsion_stiffness"),
                     7: ("boom.EI_horizontal",), 8: ("boom.EI_vertical",),
                     13: ("hoist.rope_EA",), 14: ("bearing.stiffness",)}


def _modes(model: CraneModel, x: np.ndarray, fast=None):
    """Eigenvalues of the linearization at x and, per eigenvalue, the coordinate with
    the largest kinetic share in its mode. ``fast``: the model's native stepper (the
    same equations) or None."""
    A = first_order_matrix(model, x, rhs=fast.rhs if fast is not None else None)
    lam, vec = np.linalg.eig(A)
    free = model.drives.free
    evaluate = fast.evaluate if fast is not None else model.evaluate
    _, d = evaluate(x, np.zeros(14), diagnostics=True)
    M = d["M"][np.ix_(free, free)]
    v = vec[:len(free)]
    share = np.abs(np.conj(v) * (M @ v))
    return lam, [int(free[k]) for k in np.argmax(share, axis=0)]


def _oscillator_roots(m: float, c: float, k: float) -> np.ndarray:
    return np.roots([m, c, k]) if k > 0 else np.array([-c / m])


def impact_modes(model: CraneModel, x0: np.ndarray) -> list[tuple[np.ndarray, str, bool]]:
    """Roots of the hook load bouncing on the rope and on the ground contact (each a
    mass-spring-damper with the load and hook mass), the parameter that sets each, and
    whether the run excites it hard enough to be resolved, not only kept stable: the
    lift-off of a load that starts on the ground (lift cases 2 and 3)."""
    v = model.par
    m = model.m_hook_load
    on_ground = int(v["load.lift_case"]) in (2, 3)
    out = []
    k_start = k_min = 0.0
    c_start = 0.0
    if model.hoist_mode == ELASTIC:
        ea, dead = v["hoist.rope_EA"], v["hoist.dead_length"]
        # k = n^2 EA / (n l_u + l_dead) is largest at the shortest rope the winch allows
        k_min = rope_stiffness(ROPE_MIN, model.falls, ea, dead)[0]
        k_start = rope_stiffness(float(x0[36]), model.falls, ea, dead)[0]
        c_start = 2.0 * v["hoist.damping_ratio"] * math.sqrt(k_start * m)
        out.append((_oscillator_roots(m, 2.0 * v["hoist.damping_ratio"] * math.sqrt(k_min * m), k_min),
                    "hoist.rope_EA", on_ground))
        if not on_ground:
            # the hanging load's rope mode near the start length, which the hoist rings
            out.append((_oscillator_roots(m, c_start, k_start), "rope_hanging", True))
    k_g, c_g = v["load.ground_stiffness"], v["load.ground_damping"]
    if c_g * c_g > 4 * m * k_g:
        key = "load.ground_damping"              # overdamped: the damper's root -c/m limits
    else:
        key = "load.ground_stiffness" if k_g >= k_start else "hoist.rope_EA"
    # at lift-off the rope is near its start length
    out.append((_oscillator_roots(m, c_g + c_start, k_g + k_start), key, on_ground))
    return out


def hanging_state(model: CraneModel):
    """Static state with the load hanging on the taut rope (None if there is none)."""
    from .statics import EquilibriumError, initial_state
    v = dict(model.par, **{"load.lift_case": 1, "load.ground_level": NO_GROUND})
    try:
        hanging = CraneModel(v, backend=model.backend)
        from .native import NativeStepper
        st = NativeStepper.for_model(hanging)
        x, _ = initial_state(hanging, st.evaluate if st else None)
        return hanging, x, st
    except (EquilibriumError, ValueError):
        return None


def choose_sub_step(model: CraneModel, x0: np.ndarray, fast=None) -> tuple[float, str]:
    """(sub-step [s], the parameter that limits it) for a run starting at x0; ``fast``:
    the model's native stepper or None."""
    v = model.par
    lam, coords = _modes(model, x0, fast)
    lam, causes = list(lam), [_name(model, c) for c in coords]
    # an impact load (lift case 4: released at t = 0 at the boom tip) rings the boom and
    # bearing modes hard: resolved, not only kept stable
    impact = int(v["load.lift_case"]) == 4
    resolve_start = [RESOLUTION["impact"] if impact and c in (7, 8, 14) else math.inf for c in coords]
    if int(v["load.lift_case"]) in (2, 3) and model.hoist_mode == ELASTIC:
        hang = hanging_state(model)
        if hang is not None:
            l2, c2 = _modes(*hang)
            lam += list(l2)
            causes += [_name(model, c) for c in c2]
    if len(model.drives.kinematic):
        lam.append(-1.0 / model.tau)                # a speed follower: first-order lag
        causes.append("drive.time_constant")
    resolve = []                                    # impact modes: h |lambda| to resolve them
    for i, (roots, key, resolved) in enumerate(impact_modes(model, x0)):
        lam += list(roots)
        causes += ["hoist.rope_EA" if key == "rope_hanging" else key] * len(roots)
        if key == "rope_hanging":
            r = RESOLUTION["rope_hanging"]
        else:
            r = RESOLUTION["hoist.rope_EA" if i == 0 and model.hoist_mode == ELASTIC else "contact"]
        resolve += [r if resolved else math.inf] * len(roots)
    resolve = np.array(resolve_start + [math.inf] * (len(lam) - len(resolve) - len(resolve_start)) + resolve)
    lam = np.asarray(lam, dtype=complex)
    bound = np.minimum(STABILITY_MARGIN * rk4_step_limits(lam), resolve / np.maximum(np.abs(lam), 1e-300))
    i = int(np.argmin(bound))
    if bound[i] >= v["solver.max_step"]:
        return float(v["solver.max_step"]), "solver.max_step"
    return float(bound[i]), causes[i]


def _name(model: CraneModel, coord: int) -> str:
    """The stiffest parameter behind coordinate ``coord``'s mode."""
    names = _COORD_PARAMETERS.get(coord)
    if names == "support":
        names = ("tyre.stiffness",) if model.tyres else ("ground.stiffness", "outrigger.stiffness")
    if not names:
        return f"the mode of q{coord}"
    return max(names, key=lambda n: model.par[n])


def warn_if_tiny(h: float, cause: str, par: dict) -> bool:
    """Log one warning if the sub-step is tiny; True if it did."""
    if h >= TINY:
        return False
    value = par.get(cause)
    what = f"{cause} = {value:g}" if value is not None else cause
    log.warning("%s forces an RK4 sub-step of %.3g ms (%d sub-steps per second of simulated time); "
                "the run will be slow", what, h * 1e3, math.ceil(1.0 / h))
    return True

