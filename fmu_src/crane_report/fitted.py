"""What the calibration fitted: the paper runs' hoist step and the rope force it makes,
a second calibration with a physically bounded hoist start and the Table 1 cells that
survive it, and what the fitted stiffnesses stand for."""
from __future__ import annotations

import dataclasses
import math
import time

import matplotlib.pyplot as plt
import numpy as np

from truck_crane.calibration import (ACCEL_RANGE, BOUNDED_FORCE_MAX, BOUNDED_SPEED_MAX, EI_HORIZONTAL_OVER_VERTICAL,
                                     START_GRID, START_WINDOW, bounded_case, calibrate_bounded, hook_load,
                                     stiffness_overrides)
from truck_crane.parameters import PARAMETERS
from truck_crane.scenarios import PAPER_HOIST_SPEED, PAPER_STEP_TIME, paper_case

from .context import Context, Section, g, md_table
from .references import BEARING_TILT_CLASS, PAPER_TABLE1
from .table1 import COORDS, UNIT, extremes, paper_runs, paper_targets, pct

FINE = 0.001            # s: output grid of the rope-force histories (the start lasts ~25 ms)
HISTORY = 1.0           # s
START = 0.05            # s: "the start" = the first 50 ms
CELL_TOLERANCE = 0.10   # a Table 1 cell survives within the case I calibration's tolerance


def _fine(sc):
    return dataclasses.replace(sc, duration=HISTORY, output_interval=FINE)


def _peaks(r, w: float) -> dict:
    t, f = r["time"], r["rope.force"]
    v = -r["qd[13]"]
    early = t <= START + 1e-12
    return {"F0": float(f[0]), "F0_w": float(f[0] / w), "start_w": float(f[early].max() / w),
            "after_w": float(f[~early].max() / w), "t_after": float(t[~early][f[~early].argmax()]),
            "t99": float(t[np.argmax(v >= 0.99 * v[-1])]), "speed": float(v[-1])}


def bounded_runs(ctx: Context, fit: dict) -> dict:
    over = stiffness_overrides(fit["boom.EI_vertical"], fit["bearing.stiffness"])
    return {c: ctx.run(f"paper_case{i}_bounded", bounded_case(i, fit["hoist_speed"], fit["hoist.max_accel"], **over))
            for i, c in ((1, "I"), (2, "II"))}


def section_fitted(ctx: Context) -> Section:
    t0 = time.perf_counter()
    w = hook_load(paper_case(1).parameters)
    falls = PARAMETERS["hoist.falls"].value
    fit = calibrate_bounded(log=lambda *a: None)
    over_b = stiffness_overrides(fit["boom.EI_vertical"], fit["bearing.stiffness"])
    hist = {"step, case I": ctx.run("paper_case1_fine", _fine(paper_case(1))),
            "step, case II": ctx.run("paper_case2_fine", _fine(paper_case(2))),
            "bounded, case I": ctx.run("paper_case1_bounded_fine", _fine(bounded_case(1, fit["hoist_speed"], fit["hoist.max_accel"], **over_b))),
            "bounded, case II": ctx.run("paper_case2_bounded_fine", _fine(bounded_case(2, fit["hoist_speed"], fit["hoist.max_accel"], **over_b)))}
    quiet = ctx.run("paper_case2_no_hoist_fine", _fine(paper_case(2, 0.0)))
    peaks = {k: _peaks(r, w) for k, r in hist.items()}
    peaks_quiet = _peaks(quiet, w)
    prow = [[k, g(p["speed"], 3), g(falls * p["speed"], 3), f"{1e3 * p['t99']:.0f}", g(p["F0"] / 1e3, 4), g(p["F0_w"], 3),
             g(p["start_w"], 3), g(p["after_w"], 3), f"{p['t_after']:.3f}"] for k, p in peaks.items()]
    prow.append(["impact load alone (case II, hoist at rest)", "0", "0", "-", g(peaks_quiet["F0"] / 1e3, 4),
                 g(peaks_quiet["F0_w"], 3), g(peaks_quiet["start_w"], 3), g(peaks_quiet["after_w"], 3),
                 f"{peaks_quiet['t_after']:.3f}"])
    fig, axs = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
    for k, r in hist.items():
        ls = "-" if k.startswith("step") else "--"
        axs[0].plot(r["time"], r["rope.force"] / w, ls=ls, label=k)
        axs[1].plot(r["time"], -r["qd[13]"], ls=ls, label=k)
    axs[0].axhline(BOUNDED_FORCE_MAX, color="k", lw=0.6, ls=":")
    axs[0].set_ylabel("rope force / hook load")
    axs[1].set_ylabel("hook speed -dq13/dt [m/s]")
    axs[1].set_xlabel("t [s]")
    axs[0].set_title("paper runs: rope force and hoist start (1 ms grid)")
    for a in axs:
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    fig_md = ctx.save(fig, "paper_rope_force")

    step = paper_runs(ctx)
    bounded = bounded_runs(ctx, fit)
    ms, mb = {c: extremes(r) for c, r in step.items()}, {c: extremes(r) for c, r in bounded.items()}
    cells, survive, lost, gained = [], [], [], []
    for n in COORDS:
        for c in ("I", "II"):
            for k in ("max", "min", "ampl"):
                p = PAPER_TABLE1[n][c][k]
                if not p:
                    continue
                es, eb = ms[c][n][k] / p - 1, mb[c][n][k] / p - 1
                ok_s, ok_b = abs(es) <= CELL_TOLERANCE, abs(eb) <= CELL_TOLERANCE
                name = f"{n} {c} {k}"
                (survive if ok_s and ok_b else lost if ok_s else gained if ok_b else []).append(name)
                cells.append([f"{n} [{UNIT[n]}]", c, k, g(p, 5), g(ms[c][n][k], 4), pct(es), g(mb[c][n][k], 4), pct(eb),
                              f"{'yes' if ok_s else 'no'} / {'yes' if ok_b else 'no'}"])
    ts, tb = paper_targets(step), paper_targets(bounded)
    trows = [[k, g(t["paper"], 4), g(t["model"], 4), pct(t["error"]), "yes" if t["met"] else "**no**",
              g(tb[k]["model"], 4), pct(tb[k]["error"]), "yes" if tb[k]["met"] else "**no**",
              f"{100 * t['tolerance']:.0f} %"] for k, t in ts.items()]
    t_surv = [k for k in ts if ts[k]["met"] and tb[k]["met"]]
    ei_v, c14 = PARAMETERS["boom.EI_vertical"].value, PARAMETERS["bearing.stiffness"].value
    res_b = fit["residuals"]
    numbers = {"rope_peaks": peaks, "rope_peaks_impact_alone": peaks_quiet, "hook_load_N": w, "bounded_fit": fit,
               "cells_surviving": survive, "cells_lost": lost, "cells_bounded_only": gained, "targets_bounded": tb, "targets_surviving": t_surv,
               "ei_cantilever_equivalent": 4.0 / 3.0 * ei_v}
    st = peaks["step, case I"]
    md = f"""**The hoist step.** The calibration (section 1.1) fits the paper run's hoist speed with
the stiffnesses: {g(PAPER_HOIST_SPEED, 3)} m/s of hook speed, reached as a velocity step
(`hoist.max_accel` 100 m/s2, `drive.time_constant` {1e3 * PAPER_STEP_TIME:g} ms: within 1 % after
{1e3 * st['t99']:.0f} ms), {g(falls * PAPER_HOIST_SPEED, 3)} m/s of line at the drum with {falls} falls. With the rigid rope
the rope force is the constraint reaction, so the step's acceleration goes straight into
it: at t = 0 the rope carries {g(st['F0'] / 1e3, 4)} kN, {g(st['F0_w'], 3)} times the hook load of
{g(w / 1e3, 3)} kN (load and hook block). Rope force histories of the paper runs on a
{1e3 * FINE:g} ms grid ("start" = the first {1e3 * START:g} ms; "after" = the largest value later):

{md_table(["run", "hook speed [m/s]", "line speed at the drum [m/s]", "99 % speed at [ms]", "rope force at t = 0 [kN]", "at t = 0 / hook load", "start peak / hook load", "after peak / hook load", "after peak at [s]"], prow)}

{fig_md}

After the start the step run's rope force stays below {g(st['after_w'], 3)} times the hook load
in case I; in case II the impact load alone (hoist at rest) already gives
{g(peaks_quiet['after_w'], 3)} times. The step at t = 0 is what no winch delivers: the calibrated
case I extremes come from a start that pulls {g(st['F0_w'], 2)} times the hook load.

**A calibration with a physical hoist start** (`truck_crane.calibration.calibrate_bounded`,
`python -m truck_crane.calibration --bounded`): the same four case I numbers, with EI_v,
c14, the hook speed (at most {BOUNDED_SPEED_MAX:g} m/s) and the winch's acceleration
(`hoist.max_accel`, {ACCEL_RANGE[0]:g}-{ACCEL_RANGE[1]:g} m/s2) fitted, and the rope force held at most
{BOUNDED_FORCE_MAX:g} times the hook load. It ends on its bounds: hook speed
{g(fit['hoist_speed'], 3)} m/s, acceleration {g(fit['hoist.max_accel'], 3)} m/s2 (rope force
{g(fit['rope_peak_over_hook_load'], 4)} times the hook load, read on a {1e3 * START_GRID:g} ms grid over the first
{START_WINDOW:g} s; {g(peaks['bounded, case I']['start_w'], 4)} on the {1e3 * FINE:g} ms grid of the histories),
EI_v {g(fit['boom.EI_vertical'], 3)} N m2, c14 {g(fit['bearing.stiffness'], 3)} N m/rad (step fit: {g(ei_v, 3)} and
{g(c14, 3)}). Its case I residuals: {', '.join(f'{a} {b} {pct(r)}' for (a, b), r in res_b.items())}.
Table 1, paper / step fit (the shipped values) / bounded fit; a cell survives if it is
within {100 * CELL_TOLERANCE:.0f} % with both:

{md_table(["coordinate", "case", "", "paper", "step fit", "error", "bounded fit", "error", f"within {100 * CELL_TOLERANCE:.0f} %: step / bounded"], cells)}

Cells within {100 * CELL_TOLERANCE:.0f} % with the step fit that survive the bounded start: {', '.join(survive) or 'none'};
lost: {', '.join(lost) or 'none'}; within {100 * CELL_TOLERANCE:.0f} % with the bounded start only (not fitted there
either, so by coincidence of a smaller swing): {', '.join(gained) or 'none'}. The targets of section 1:

{md_table(["target", "paper", "step fit", "error", "met", "bounded fit", "error", "met", "tolerance"], trows)}

Targets met with both: {', '.join(t_surv) or 'none'}. A physical start gives the paper's
deflection levels but not its ranges: the ranges of q8 and q14 in case I come out
{pct(mb['I']['q[8]']['ampl'] / PAPER_TABLE1['q[8]']['I']['ampl'] - 1)} and {pct(mb['I']['q[14]']['ampl'] / PAPER_TABLE1['q[14]']['I']['ampl'] - 1)}
from the paper's, and the fit trades the maxima against the minima. The paper's Table 1 needs its
idealized start.

**What the fitted values stand for.** EI_v, c14 and the hoist speed are effective values
of the paper's idealization, fitted together with its start:

- `boom.EI_vertical` = {g(ei_v, 3)} N m2 is the stiffness of the single parabola mode
  v(z) = q8 z^2 / L (paper eq. 3): its tip stiffness is 4 EI / L^3, a cantilever's is
  3 EI / L^3, so a real boom with the same tip deflection under a tip load has
  EI = 4/3 x {g(ei_v, 3)} = {g(4 * ei_v / 3, 3)} N m2 (cantilever-equivalent).
  `boom.EI_horizontal` = {g(EI_HORIZONTAL_OVER_VERTICAL, 2)} x EI_v follows it.
- `bearing.stiffness` = {g(c14, 3)} N m/rad is the only tilt compliance between the
  chassis and the boom foot in the model; a slewing-ring bearing with its bolted frames
  alone is stiffer, {g(BEARING_TILT_CLASS[0], 2)}-{g(BEARING_TILT_CLASS[1], 2)} N m/rad (class value), so c14 stands for the
  upper frame's flexibility as well.
- The hoist speed {g(PAPER_HOIST_SPEED, 3)} m/s is used only by the `paper_case` scenarios.

**The defaults users get.** The shipped `boom.EI_vertical` and `bearing.stiffness` are the
step fit's: it is the one fit that reproduces the paper's numbers (case I within
{100 * max(abs(ts[k]['error']) for k in ts if k.endswith('case I')):.1f} %), the paper's own equations prescribe its
start (every velocity zero at t = 0 with q13(t) running), and the bounded fit's
stiffnesses lie within {100 * abs(fit['boom.EI_vertical'] / ei_v - 1):.0f} % (EI_v) and
{100 * abs(fit['bearing.stiffness'] / c14 - 1):.0f} % (c14) of them: the start's idealization moves the stiffnesses
by that much, the Table 1 ranges by far more. The idealized start is not a default: the other scenarios and the
FMU keep the winch's `hoist.max_accel` {g(PARAMETERS['hoist.max_accel'].value)} m/s2 and
`drive.time_constant` {g(PARAMETERS['drive.time_constant'].value)} s. `docs/parameters.md` states this with
each value.
"""
    return Section("fitted", "What the calibration fitted", md, numbers, time.perf_counter() - t0)
