"""Paper Table 1 (lift cases I and II), Figures 3-5, boom length over tip deflection,
and the elastic rope against the paper's rigid rope."""
from __future__ import annotations

import math
import time

import matplotlib.pyplot as plt
import numpy as np

from truck_crane.calibration import FITTED, PAPER_CASE1_MAX
from truck_crane.parameters import PARAMETERS
from truck_crane.scenarios import HOIST_SPEED, HOIST_START, HOIST_STOP, slew_90, table1_case

from .context import Context, Section, g, md_table
from .references import (PAPER_L_OVER_DEFLECTION, PAPER_Q0_MIN, PAPER_Q1_MIN, PAPER_RATIO_AMPL,
                         PAPER_RATIO_MAX, PAPER_TABLE1)

COORDS = ("q[7]", "q[8]", "q[14]")
UNIT = {"q[7]": "rad", "q[8]": "rad", "q[14]": "deg"}
CASES = {"I": 1, "II": 3}          # paper case -> model lift case


def durations(ctx: Context) -> dict:
    return {"table1": 5.0 if ctx.short else 10.0, "slew": 12.0 if ctx.short else 30.0}


def table1_runs(ctx: Context) -> dict:
    d = durations(ctx)["table1"]
    return {c: ctx.run(f"table1_case{m}", table1_case(m, duration=d)) for c, m in CASES.items()}


def _stats(r, name):
    x = np.degrees(r[name]) if UNIT[name] == "deg" else r[name]
    return {"max": float(x.max()), "min": float(x.min()), "ampl": float(x.max() - x.min())}


def section_table1(ctx: Context) -> Section:
    t0 = time.perf_counter()
    runs = table1_runs(ctx)
    model = {n: {c: _stats(runs[c], n) for c in CASES} for n in COORDS}
    calibrated = {n: ("calibrated" if n in PAPER_CASE1_MAX else "predicted") for n in COORDS}
    rows = []
    for n in COORDS:
        for c in CASES:
            for k in ("max", "min", "ampl"):
                p, m = PAPER_TABLE1[n][c][k], model[n][c][k]
                role = "calibrated" if (c == "I" and k == "max" and n in PAPER_CASE1_MAX) else "predicted"
                dev = f"{100 * (m / p - 1):+.1f} %" if p else "-"
                rows.append([f"{n} [{UNIT[n]}]", c, k, g(p, 5), g(m, 5), dev, role])
    ratios = []
    numbers = {"model": model, "ratio_max": {}, "ratio_ampl": {}}
    for n in COORDS:
        rm = model[n]["II"]["max"] / model[n]["I"]["max"]
        ra = model[n]["II"]["ampl"] / model[n]["I"]["ampl"]
        numbers["ratio_max"][n], numbers["ratio_ampl"][n] = rm, ra
        ratios.append([n, g(PAPER_RATIO_MAX[n], 3), g(rm, 3), g(PAPER_RATIO_AMPL[n], 3), g(ra, 3)])
    numbers["case1_max_rel_error"] = {n: model[n]["I"]["max"] / PAPER_TABLE1[n]["I"]["max"] - 1 for n in COORDS}

    # Figures 3-5 of the paper: q0, q1 (support compressions) and q14 against time
    figs = []
    for name, label, scale, unit in (("q[0]", "q0, compression at S0", 1e3, "mm"),
                                     ("q[1]", "q1, compression at S1", 1e3, "mm"),
                                     ("q[14]", "q14, bearing tilt", math.degrees(1), "deg")):
        fig, ax = plt.subplots(figsize=(6.4, 3.4))
        for c, m in CASES.items():
            r = runs[c]
            ax.plot(r["time"], scale * r[name], label=f"{c} (model lift case {m})")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.set_title(f"{label} (paper Fig. {3 + ['q[0]', 'q[1]', 'q[14]'].index(name)})")
        ax.axvspan(HOIST_START, HOIST_STOP, color="0.9", label="winch running")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        figs.append(ctx.save(fig, f"table1_{name.replace('[', '').replace(']', '')}"))
    fig, axs = plt.subplots(2, 1, figsize=(6.4, 5), sharex=True)
    for c in CASES:
        axs[0].plot(runs[c]["time"], runs[c]["q[8]"], label=c)
        axs[1].plot(runs[c]["time"], runs[c]["rope.force"] / 1e3, label=c)
    axs[0].set_ylabel("q8 [rad]")
    axs[1].set_ylabel("rope force [kN]")
    axs[1].set_xlabel("t [s]")
    for a in axs:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    figs.append(ctx.save(fig, "table1_q8_rope"))
    q0min = {c: float(runs[c]["q[0]"].min()) for c in CASES}
    q1min = {c: float(runs[c]["q[1]"].min()) for c in CASES}
    lifted = {c: bool(runs[c]["S0.lifted"].max() or runs[c]["S1.lifted"].max()) for c in CASES}
    numbers.update(q0_min=q0min, q1_min=q1min)
    fitted = ", ".join(f"`{n}` = {g(PARAMETERS[n].value)} {PARAMETERS[n].unit}" for n in FITTED)
    md = f"""Lift of a 3 t load at slew 0 (boom over the rear), boom {g(runs['I']['q[15]'][0], 3)} m at
{g(math.degrees(runs['I']['q[12]'][0]), 3)} deg, winch {HOIST_SPEED} m/s from {HOIST_START} s to {HOIST_STOP} s
(`truck_crane.scenarios.table1_case`), {durations(ctx)['table1']:g} s simulated.
Paper case I (rope tight, force = weight) is the model's lift case 1; paper case II
(rope slack, force zero) is the model's lift case 3 (`hoist.initial_slack` =
{g(PARAMETERS['hoist.initial_slack'].value)} m).

**Calibrated** (three numbers, three parameters; `truck_crane.calibration`): the case I
maxima of q7, q8 and q14, fitted with {fitted}.
**Predicted** (not fitted, not retuned): everything else in the tables below — all
minima and amplitudes, all of case II, the ratios, the support motions and the
figures. Paper values are typed in from the paper (marked "paper"); model values are
computed by this run.

{md_table(["coordinate", "case", "", "paper", "model", "model/paper - 1", "role"], rows)}

Slack/tight ratios (case II over case I), all predicted:

{md_table(["coordinate", "paper max ratio", "model max ratio", "paper ampl. ratio", "model ampl. ratio"], ratios)}

Support motions (paper Fig. 3-4; the model's q0..q3 are compressions, > 0 pressed
into the ground): minimum of q0 {g(1e3 * q0min['I'])} mm (case I) and
{g(1e3 * q0min['II'])} mm (case II); minimum of q1 {g(1e3 * q1min['I'])} mm (I) and
{g(1e3 * q1min['II'])} mm (II). A front support lifts off: {lifted['I']} (I), {lifted['II']} (II).
The paper reports a minor separation at S0 (q0,min = {PAPER_Q0_MIN} m, paper) and
q1,min = {PAPER_Q1_MIN} m (paper), with the sign convention lost in the damaged text.

Reading: the calibrated maxima sit on the paper by construction. The model's case I
minima are much closer to the maxima than the paper's: the model starts from the
static equilibrium with the load hanging and the winch ramps up at
`hoist.max_accel`, so the boom oscillates about its static dip; the paper's case I
minima (q8 min {PAPER_TABLE1['q[8]']['I']['min']} rad, paper) suggest an initial state
further from equilibrium or an abrupt start, which the damaged text does not let us
reconstruct. The slack-rope case is the harder one in both; the model predicts the
maxima ratios listed above against the paper's.

{chr(10).join(figs)}
"""
    return Section("table1", "Paper Table 1: tight and slack lift", md, numbers, time.perf_counter() - t0)


def section_deflection(ctx: Context) -> Section:
    t0 = time.perf_counter()
    runs = table1_runs(ctx)
    slew = ctx.run("slew_90", slew_90(duration=durations(ctx)["slew"]))
    cases = {"tight lift (case I)": runs["I"], "slack lift (case II)": runs["II"], "slewing": slew}
    rows, numbers = [], {}
    for label, r in cases.items():
        ratio = 1.0 / float(r["q[8]"].max())
        numbers[label] = ratio
        rows.append([label, g(PAPER_L_OVER_DEFLECTION[label], 3), g(ratio, 3),
                     g(float(r["boom.deflection_vertical"].max()) * 1e3, 4)])
    md = f"""The tip deflects by q8 L in the luffing plane (parabolic elastic line), so the boom
length over the largest tip deflection is 1 / max q8. Slewing: `truck_crane.scenarios.slew_90`
(90 deg at 1.5 rpm with the 3 t load hanging, {durations(ctx)['slew']:g} s).

{md_table(["run", "paper L / max deflection", "model L / max deflection", "model max tip deflection [mm]"], rows)}

The tight-lift value follows from the calibrated q8 maximum; the slack-lift and slewing
values are predictions.
"""
    return Section("deflection", "Boom length over dynamic tip deflection", md, numbers, time.perf_counter() - t0)


def section_rigid_rope(ctx: Context) -> Section:
    t0 = time.perf_counter()
    runs = table1_runs(ctx)
    d = durations(ctx)["table1"]
    rigid = ctx.run("table1_case1_rigid", table1_case(1, duration=d, **{"hoist.mode": 0}))
    elastic = runs["I"]
    names = [("q[7]", 1.0, "rad"), ("q[8]", 1.0, "rad"), ("q[14]", math.degrees(1), "deg"),
             ("rope.force", 1e-3, "kN"), ("S0.force", 1e-3, "kN"), ("q[9]", 1.0, "rad")]
    rows, numbers = [], {}
    for n, s, u in names:
        a, b = rigid[n], elastic[n]
        numbers[n] = {"rigid_max": float(s * a.max()), "elastic_max": float(s * b.max()),
                      "rigid_ampl": float(s * (a.max() - a.min())), "elastic_ampl": float(s * (b.max() - b.min()))}
        ratio = b.max() / a.max() if a.max() else math.inf
        rel = f"{100 * (ratio - 1):+.2f} %" if abs(ratio - 1) < 1 else f"x {g(ratio, 3)}"
        rows.append([f"{n} [{u}]", g(s * a.max()), g(s * b.max()), rel,
                     g(s * (a.max() - a.min())), g(s * (b.max() - b.min()))])
    w = (elastic["rope.force"][0])
    phi3 = float(runs["II"]["rope.force"].max() / w)
    numbers["case3_peak_over_weight"] = phi3
    fig, axs = plt.subplots(2, 1, figsize=(6.4, 5), sharex=True)
    for r, lab in ((rigid, "rigid rope (hoist.mode 0)"), (elastic, "elastic rope (hoist.mode 2)")):
        axs[0].plot(r["time"], r["rope.force"] / 1e3, label=lab)
        axs[1].plot(r["time"], r["q[8]"], label=lab)
    axs[0].plot(runs["II"]["time"], runs["II"]["rope.force"] / 1e3, label="elastic, slack start (case 3)", lw=0.8)
    axs[0].set_ylabel("rope force [kN]")
    axs[1].set_ylabel("q8 [rad]")
    axs[1].set_xlabel("t [s]")
    for a in axs:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    fig_md = ctx.save(fig, "rope_rigid_vs_elastic")
    md = f"""Lift case 1 (tight rope) with the paper's rigid rope (`hoist.mode` 0: q13 follows
the winch command, the rope force is the constraint reaction) against the elastic rope
(`hoist.mode` 2, the default: k = n^2 EA / (n l_u + l_dead)), same winch profile.

{md_table(["output", "rigid max", "elastic max", "elastic/rigid - 1", "rigid ampl.", "elastic ampl."], rows)}

What changes in case 1: with a rigid rope the winch acceleration is passed to the
load and the structure at once; the elastic rope adds the hook-rope mode, so the rope
force overshoots and rings at the rope frequency, and the boom and bearing see that
ringing (the differences above). The calibrated maxima were fitted with the elastic
rope; with the rigid rope they move by the amounts shown. The exception is q7: its
case-1 maximum was calibrated through the lateral fleet offset of the lead line
(`hoist.drum_y`), whose pull on the boom tip exists only when the rope is a force
element. With the rigid rope the lead line carries no force, the boom is loaded only in
its luffing plane, and q7 drops to the small value left by the load sway
(rigid/elastic above) — the rigid mode cannot reproduce the paper's q7.

Case 3 (slack rope): the rigid mode cannot represent it — a rigid rope is either
holding the load or not, and the model refuses `hoist.mode` 0 with lift cases 2 and 3.
The paper handles the slack case in two phases (take-up, then the lift from dynamic
balance); the elastic rope does this in one run: the winch reels in the slack at full
speed, the rope tightens with the winch at speed and the load is jerked off the ground.
The peak rope force is then {g(phi3, 4)} times the static hook load (at
{HOIST_SPEED} m/s), which is the dynamic factor examined in its own section.

{fig_md}
"""
    return Section("rope", "Elastic rope against the paper's rigid rope", md, numbers, time.perf_counter() - t0)
