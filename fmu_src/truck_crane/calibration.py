"""Calibration on the paper's Table 1, case I, read as the paper computed it.

Fitted: the boom's bending stiffness in the luffing plane (``boom.EI_vertical``), the
tilt stiffness of the slewing bearing (``bearing.stiffness``, c14) and the hoist speed
of the paper's run (not stated in the paper; kept within 0.1-1.0 m/s). Targets: the
maximum and minimum of q8 (from the unloaded boom, ``boom.dip_vertical_paper``) and of
q14 in case I (``truck_crane.scenarios.paper_case(1)``: rigid rope, load hanging,
winch started as a velocity step, the boom at the paper's slew 0). Four numbers, three
parameters, least squares. ``boom.EI_horizontal`` follows as twice the fitted vertical
value (its stated basis). Nothing else is tuned; case II (the impact load) is then a
prediction.

The fitted values are effective values of the paper's idealization: the fitted hoist
step (reached in about 25 ms) puts several times the hook load into the rigid rope at
t = 0. ``calibrate_bounded`` repeats the fit with a physically bounded hoist start
(speed at most ``BOUNDED_SPEED_MAX``, the winch's acceleration fitted too, the rope
force at most ``BOUNDED_FORCE_MAX`` times the hook load), to show which of the paper's
numbers a physical start can give.

Run ``python -m truck_crane.calibration [--bounded]`` to reproduce; it prints the
fitted values and the residuals, which are then written into data/ad16.toml (EI_v,
EI_h, c14) and scenarios.PAPER_HOIST_SPEED by hand.
"""
from __future__ import annotations

import argparse
import dataclasses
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
SPEED_RANGE = (0.1, 1.0)                 # m/s, the range the paper-run fit may use
# A physical hoist start: hook speed at most 0.4 m/s (a fast hydraulic winch on four
# falls, 1.6 m/s of line), the winch's acceleration fitted within ACCEL_RANGE, and the
# rope force at most 1.5 times the hook load at any time.
BOUNDED_SPEED_MAX = 0.4                  # m/s
BOUNDED_FORCE_MAX = 1.5                  # peak rope force / hook load
ACCEL_RANGE = (0.1, 20.0)                # m/s2, hoist.max_accel of the bounded start
FORCE_PENALTY = 10.0                     # residual per unit of relative excess force
# the start's force peak lies between the 10 ms outputs: it is read on a fine grid
START_WINDOW, START_GRID = 0.1, 0.0005   # s


def case_extremes(result) -> dict:
    """{(coordinate, max|min): value} of a paper run: q8 from the unloaded boom, q14."""
    q8, q14 = result["boom.dip_vertical_paper"], result["q[14]"]
    return {("q8", "max"): float(q8.max()), ("q8", "min"): float(q8.min()),
            ("q14", "max"): float(q14.max()), ("q14", "min"): float(q14.min())}


def stiffness_overrides(ei_v: float, c14: float) -> dict:
    return {"boom.EI_vertical": ei_v, "boom.EI_horizontal": EI_HORIZONTAL_OVER_VERTICAL * ei_v,
            "bearing.stiffness": c14}


def hook_load(params: dict) -> float:
    """Static hook load [N]: load and hook block."""
    from .parameters import resolve_parameters
    v = resolve_parameters(params)
    return (v["load.mass"] + v["load.hook_mass"]) * v["environment.gravity"]


def case1_extremes(ei_v: float, c14: float, speed: float, backend: str = "auto", base=None) -> dict:
    over = dict(base or {}, **stiffness_overrides(ei_v, c14))
    res = run_scenario(paper_case(1, speed, **over), backend=backend)
    return case_extremes(res)


def _fit(residual, x0, lo, hi):
    """least_squares over y = 1 + log(x / x0): steps of diff_step are 1 % changes."""
    ref = np.log(x0)

    def values(y):
        return np.exp(np.asarray(y) - 1 + ref)

    sol = least_squares(lambda y: residual(values(y)), np.ones(len(x0)), bounds=(1 + np.log(lo) - ref,
                        1 + np.log(hi) - ref), diff_step=0.01, xtol=1e-6, ftol=1e-8)
    return values(sol.x), sol


def calibrate(start=None, backend: str = "auto", log=print, base=None) -> dict:
    """Least-squares fit of EI_v, c14 and the hoist speed on the four case-I extremes
    (``base``: other parameter overrides held fixed during the fit).

    Returns {"boom.EI_vertical", "bearing.stiffness", "hoist_speed", "residuals"}.
    """
    from .parameters import default_parameters
    d = default_parameters()
    x0 = start or (d["boom.EI_vertical"], d["bearing.stiffness"], PAPER_HOIST_SPEED)

    def residual(x):
        ei_v, c14, speed = x
        m = case1_extremes(ei_v, c14, speed, backend, base)
        r = np.array([m[k] / PAPER_CASE1[k] - 1.0 for k in PAPER_CASE1])
        log(f"EI_v {ei_v:.4g}  c14 {c14:.4g}  v {speed:.4f}  residuals {np.round(r, 4)}")
        return r

    (ei_v, c14, speed), sol = _fit(residual, x0, [1e7, 1e6, SPEED_RANGE[0]], [1e9, 1e9, SPEED_RANGE[1]])
    return {"boom.EI_vertical": float(ei_v), "bearing.stiffness": float(c14), "hoist_speed": float(speed),
            "residuals": dict(zip(PAPER_CASE1, map(float, sol.fun)))}


def rope_peak(scenario, result, backend: str = "auto") -> float:
    """Peak rope force of a run [N]: its output grid, and the first START_WINDOW
    seconds again on a START_GRID grid (the start's peak falls between outputs)."""
    start = dataclasses.replace(scenario, duration=START_WINDOW, output_interval=START_GRID)
    return max(float(result["rope.force"].max()), float(run_scenario(start, backend=backend)["rope.force"].max()))


def bounded_case(case: int, speed: float, accel: float, **overrides):
    """A paper run with a physical hoist start: the winch ramps to ``speed`` at
    ``accel`` (``hoist.max_accel``) instead of the paper's velocity step."""
    return paper_case(case, speed, **dict({"hoist.max_accel": accel}, **overrides))


def calibrate_bounded(start=None, backend: str = "auto", log=print, base=None) -> dict:
    """The case I fit with a physically bounded hoist start: EI_v, c14, the hoist speed
    (at most BOUNDED_SPEED_MAX) and the winch acceleration (ACCEL_RANGE), with the peak
    rope force held at most BOUNDED_FORCE_MAX times the hook load (a penalty residual).

    Returns {"boom.EI_vertical", "bearing.stiffness", "hoist_speed", "hoist.max_accel",
    "rope_peak_over_hook_load", "residuals"} (residuals of the four case I extremes).
    """
    from .parameters import default_parameters
    d = default_parameters()
    x0 = start or (d["boom.EI_vertical"], d["bearing.stiffness"], BOUNDED_SPEED_MAX, 5.0)
    found = {}

    def residual(x):
        ei_v, c14, speed, accel = x
        sc = bounded_case(1, speed, accel, **dict(base or {}, **stiffness_overrides(ei_v, c14)))
        res = run_scenario(sc, backend=backend)
        m = case_extremes(res)
        phi = rope_peak(sc, res, backend) / hook_load(sc.parameters)
        r = [m[k] / PAPER_CASE1[k] - 1.0 for k in PAPER_CASE1]
        r.append(FORCE_PENALTY * max(0.0, phi / BOUNDED_FORCE_MAX - 1.0))
        found[tuple(x)] = (phi, r[:4])
        log(f"EI_v {ei_v:.4g}  c14 {c14:.4g}  v {speed:.4f}  a {accel:.3g}  F/W {phi:.3f}  "
            f"residuals {np.round(r, 4)}")
        return np.array(r)

    x, _ = _fit(residual, x0, [1e7, 1e6, SPEED_RANGE[0], ACCEL_RANGE[0]],
                [1e9, 1e9, BOUNDED_SPEED_MAX, ACCEL_RANGE[1]])
    if tuple(x) not in found:
        residual(x)
    phi, r = found[tuple(x)]
    return {"boom.EI_vertical": float(x[0]), "bearing.stiffness": float(x[1]), "hoist_speed": float(x[2]),
            "hoist.max_accel": float(x[3]), "rope_peak_over_hook_load": phi,
            "residuals": dict(zip(PAPER_CASE1, map(float, r)))}


def main(argv=None) -> int:
    # help: the first paragraph of the module text and what a run prints (it runs the
    # fit only without --help: some hundred simulations)
    paragraphs = __doc__.split("\n\n")
    ap = argparse.ArgumentParser(prog="python -m truck_crane.calibration", description=" ".join(paragraphs[:2]),
                                 epilog=paragraphs[-1].replace("Run ``python -m truck_crane.calibration "
                                                               "[--bounded]`` to reproduce; it", "A run"))
    ap.add_argument("--bounded", action="store_true",
                    help=f"physical hoist start: speed <= {BOUNDED_SPEED_MAX} m/s, rope force <= "
                         f"{BOUNDED_FORCE_MAX} x hook load")
    args = ap.parse_args(argv)
    fit = calibrate_bounded() if args.bounded else calibrate()
    print("fitted:", {k: v for k, v in fit.items() if k != "residuals"})
    print("case I residuals (model/paper - 1):", {f"{a} {b}": f"{r:+.4f}" for (a, b), r in fit["residuals"].items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
