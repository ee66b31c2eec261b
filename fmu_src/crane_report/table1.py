"""Paper Table 1 on the paper's own terms (impact load, rigid rope, velocity-step hoist,
q8 from the unloaded boom), the physical lift beside it, boom length over tip
deflection, and the elastic rope against the paper's rigid rope. The readings of the
paper's slew 0 are in orientation.py, q7 in q7.py, the calibration's meaning in
fitted.py."""
from __future__ import annotations

import math
import time

import matplotlib.pyplot as plt
import numpy as np

from truck_crane.calibration import FITTED, PAPER_CASE1, SPEED_RANGE, calibrate, stiffness_overrides
from truck_crane.linearize import damped_modes
from truck_crane.simulator import CraneSimulator
from truck_crane.parameters import PARAMETERS
from truck_crane.scenarios import (HOIST_SPEED, HOIST_START, HOIST_STOP, PAPER_DURATION, PAPER_HOIST_SPEED,
                                   PAPER_SLEW, paper_case, slew_90, table1_case)

from .context import Context, Section, g, md_table
from .references import PAPER_L_OVER_DEFLECTION, PAPER_RATIO_AMPL, PAPER_RATIO_MAX, PAPER_TABLE1

COORDS = ("q[7]", "q[8]", "q[14]")
UNIT = {"q[7]": "rad", "q[8]": "rad", "q[14]": "deg"}
# the model output that is the paper's coordinate: q8 from the unloaded boom
SOURCE = {"q[7]": "q[7]", "q[8]": "boom.dip_vertical_paper", "q[14]": "q[14]"}
PHYSICAL = {"I": 1, "II": 3}       # paper case -> model lift case of the physical lift
# Targets of the paper comparison: (key, paper value, relative tolerance)
TARGETS_II = (("q8 max, case II", 0.02221, 0.15), ("q8 max ratio II/I", 1.46, 0.15),
              ("q8 amplitude ratio II/I", 2.62, 0.15), ("q14 max ratio II/I", 1.23, 0.25),
              ("q14 amplitude ratio II/I", 1.96, 0.25), ("boom length / max deflection, case II", 45.0, 0.15))
def durations(ctx: Context) -> dict:
    return {"table1": 5.0 if ctx.short else 10.0, "slew": 12.0 if ctx.short else 30.0}


def paper_runs(ctx: Context) -> dict:
    """The paper's two runs (cheap: both cases in well under a second)."""
    return {"I": ctx.run("paper_case1", paper_case(1)), "II": ctx.run("paper_case2", paper_case(2))}


def table1_runs(ctx: Context) -> dict:
    """The physical lifts beside the paper runs: elastic rope, winch ramped, load hanging
    (I) or on the ground (II), at the paper's slew 0 (``PAPER_SLEW``)."""
    d = durations(ctx)["table1"]
    return {c: ctx.run(f"table1_case{m}_paper_slew", table1_case(m, duration=d, **{"slew.angle_start": PAPER_SLEW}))
            for c, m in PHYSICAL.items()}


def extremes(r) -> dict:
    """{coordinate: {max, min, ampl}} in the paper's units (q7, q8 rad from the paper's
    zero where the run has it, q14 deg)."""
    out = {}
    for n in COORDS:
        x = r[SOURCE[n]]
        x = np.degrees(x) if UNIT[n] == "deg" else x
        out[n] = {"max": float(x.max()), "min": float(x.min()), "ampl": float(x.max() - x.min())}
    return out


def paper_targets(runs: dict) -> dict:
    """Every target of the Table 1 comparison: {key: {paper, model, error, tolerance, met, role}}.

    Case I: q8 and q14, max and min, within 10 % (calibrated). Case II: predicted."""
    m = {c: extremes(r) for c, r in runs.items()}
    out = {}
    for (coord, k), paper in PAPER_CASE1.items():
        n = f"q[{coord[1:]}]"
        p = PAPER_TABLE1[n]["I"][k]
        out[f"{coord} {k}, case I"] = (p, m["I"][n][k], 0.10, "calibrated")
    model_ii = {"q8 max, case II": m["II"]["q[8]"]["max"],
                "q8 max ratio II/I": m["II"]["q[8]"]["max"] / m["I"]["q[8]"]["max"],
                "q8 amplitude ratio II/I": m["II"]["q[8]"]["ampl"] / m["I"]["q[8]"]["ampl"],
                "q14 max ratio II/I": m["II"]["q[14]"]["max"] / m["I"]["q[14]"]["max"],
                "q14 amplitude ratio II/I": m["II"]["q[14]"]["ampl"] / m["I"]["q[14]"]["ampl"],
                "boom length / max deflection, case II": 1.0 / m["II"]["q[8]"]["max"]}
    for key, paper, tol in TARGETS_II:
        out[key] = (paper, model_ii[key], tol, "predicted")
    return {k: {"paper": p, "model": v, "error": v / p - 1, "tolerance": t, "met": abs(v / p - 1) <= t,
                "role": role} for k, (p, v, t, role) in out.items()}


def _role(n, case, k):
    if case == "I" and n in ("q[8]", "q[14]") and k in ("max", "min"):
        return "calibrated"
    if case == "I" and n in ("q[8]", "q[14]"):
        return "from calibrated"
    return "predicted"


def bearing_mode_damping(params: dict) -> float:
    """Damping ratio of the mode in which the bearing tilt q14 dominates (lowest such)."""
    sim = CraneSimulator(params)
    sim.initialize()
    return next(z for f, z, c, _ in damped_modes(sim.model, sim.x) if c == 14)


def light_bearing_damping(ctx: Context, ratio: float = 0.01) -> dict:
    """The calibration and the case II prediction repeated with the bearing mode at
    ``ratio`` of critical (below the 2-5 % the parameters keep): how much the paper's
    case II depends on that damping."""
    base = paper_case(1).parameters
    r0 = PARAMETERS["bearing.damping_ratio"].value
    zeta0 = bearing_mode_damping(base)
    # the mode's ratio is linear in bearing.damping_ratio (the per-mode share), plus what
    # the other dampers give it
    zeta_none = bearing_mode_damping(dict(base, **{"bearing.damping_ratio": 0.0}))
    r = max(r0 * (ratio - zeta_none) / (zeta0 - zeta_none), 0.0)
    over = {"bearing.damping_ratio": r}
    zeta = bearing_mode_damping(dict(base, **over))
    fit = calibrate(base=over, log=lambda *a: None)
    fitted = dict(over, **stiffness_overrides(fit["boom.EI_vertical"], fit["bearing.stiffness"]))
    runs = {c: ctx.run(f"paper_case{i}_light_bearing", paper_case(i, fit["hoist_speed"], **fitted))
            for i, c in ((1, "I"), (2, "II"))}
    return {"bearing_ratio": r, "zeta": zeta, "zeta_default": zeta0, "fit": fit, "targets": paper_targets(runs)}


def pct(x):
    return f"{100 * x:+.1f} %"


def section_table1(ctx: Context) -> Section:
    t0 = time.perf_counter()
    runs = paper_runs(ctx)
    model = {c: extremes(r) for c, r in runs.items()}
    rows = []
    for n in COORDS:
        for c in ("I", "II"):
            for k in ("max", "min", "ampl"):
                p, m = PAPER_TABLE1[n][c][k], model[c][n][k]
                rows.append([f"{n} [{UNIT[n]}]", c, k, g(p, 5), g(m, 5), pct(m / p - 1) if p else "-",
                             _role(n, c, k)])
    targets = paper_targets(runs)
    trows = [[k, g(t["paper"], 4), g(t["model"], 4), pct(t["error"]), f"{100 * t['tolerance']:.0f} %",
              "yes" if t["met"] else "**no**", t["role"]] for k, t in targets.items()]
    ratios = []
    for n in COORDS:
        rm = model["II"][n]["max"] / model["I"][n]["max"]
        ra = model["II"][n]["ampl"] / model["I"][n]["ampl"]
        ratios.append([n, g(PAPER_RATIO_MAX[n], 3), g(rm, 3), g(PAPER_RATIO_AMPL[n], 3), g(ra, 3)])
    # the same runs, shorter and longer: the extremes come from the first second
    robust = {}
    for d in (3.0, 8.0):
        robust[d] = {c: extremes(ctx.run(f"paper_case{i}_{d:g}s", paper_case(i, duration=d)))
                     for i, c in ((1, "I"), (2, "II"))}
    spread = max(abs(robust[d][c][n][k] / model[c][n][k] - 1) for d in robust for c in model
                 for n in ("q[8]", "q[14]") for k in ("max", "min") if model[c][n][k])
    # the physical lift beside it
    phys = table1_runs(ctx)
    pm = {c: extremes(r) for c, r in phys.items()}
    w_hook = (PARAMETERS["load.mass"].value + PARAMETERS["load.hook_mass"].value) * 9.81
    prow = []
    for label, f in (("q8 max, case II [rad]", lambda m: m["II"]["q[8]"]["max"]),
                     ("q8 max ratio II/I", lambda m: m["II"]["q[8]"]["max"] / m["I"]["q[8]"]["max"]),
                     ("q8 amplitude ratio II/I", lambda m: m["II"]["q[8]"]["ampl"] / m["I"]["q[8]"]["ampl"]),
                     ("q14 max ratio II/I", lambda m: m["II"]["q[14]"]["max"] / m["I"]["q[14]"]["max"]),
                     ("q14 amplitude ratio II/I", lambda m: m["II"]["q[14]"]["ampl"] / m["I"]["q[14]"]["ampl"])):
        prow.append([label, g(f({c: {n: PAPER_TABLE1[n][c] for n in COORDS} for c in ("I", "II")}), 4),
                     g(f(model), 4), g(f(pm), 4)])
    phi_paper2 = float(runs["II"]["rope.force"][1:].max() / w_hook)
    phi_phys = float(phys["II"]["rope.force"].max() / w_hook)
    light = light_bearing_damping(ctx)
    lrows = [[k, g(t["paper"], 4), g(targets[k]["model"], 4), pct(targets[k]["error"]), g(t["model"], 4),
              pct(t["error"]), f"{100 * t['tolerance']:.0f} %"] for k, t in light["targets"].items()]
    numbers = {"model": model, "targets": targets, "physical": pm,
               "duration_spread": spread, "light_bearing_damping": light, "paper_II_rope_peak_over_weight": phi_paper2,
               "physical_II_rope_peak_over_weight": phi_phys,
               "case1_rel_error": {f"{a} {b}": targets[f"{a} {b}, case I"]["error"] for a, b in PAPER_CASE1},
               "fitted": {n: PARAMETERS[n].value for n in FITTED if n in PARAMETERS} | {"hoist_speed": PAPER_HOIST_SPEED}}

    figs = []
    for name, label, scale, unit, fig_no in (("q[0]", "q0, compression at S0", 1e3, "mm", 3),
                                             ("q[1]", "q1, compression at S1", 1e3, "mm", 4),
                                             ("q[14]", "q14, bearing tilt", math.degrees(1), "deg", 5)):
        fig, ax = plt.subplots(figsize=(6.4, 3.4))
        for c, r in runs.items():
            ax.plot(r["time"], scale * r[name], label=f"paper case {c} (model)")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.set_title(f"{label} (paper Fig. {fig_no}), paper's idealization")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        figs.append(ctx.save(fig, f"table1_{name.replace('[', '').replace(']', '')}"))
    fig, axs = plt.subplots(2, 1, figsize=(6.4, 5), sharex=True)
    for c, r in runs.items():
        axs[0].plot(r["time"], r["boom.dip_vertical_paper"], label=f"paper case {c}")
        axs[1].plot(r["time"][1:], r["rope.force"][1:] / 1e3, label=f"paper case {c}")
    for c, r in phys.items():
        axs[0].plot(r["time"], r["boom.dip_vertical_paper"], ls="--", lw=0.8, label=f"physical lift case {PHYSICAL[c]}")
    axs[0].set_ylabel("q8 from unloaded boom [rad]")
    axs[1].set_ylabel("rope force [kN]")
    axs[1].set_xlabel("t [s]")
    for a in axs:
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    figs.append(ctx.save(fig, "table1_q8_rope"))
    fitted = ", ".join(f"`{n}` = {g(PARAMETERS[n].value)} {PARAMETERS[n].unit}" for n in FITTED if n in PARAMETERS)
    unmet = [k for k, t in targets.items() if not t["met"]]
    edge = [k for k, t in targets.items() if t["met"] and abs(t["error"]) > t["tolerance"] - 0.01]
    edge_note = ("; at the edge of their tolerance (within 1 point of it): " + "; ".join(
        f"{k} ({100 * targets[k]['error']:+.2f} % against {100 * targets[k]['tolerance']:.0f} %)" for k in edge)) if edge else ""
    lo, hi = SPEED_RANGE
    md = f"""### 1.1 The paper's Table 1, computed as the paper computed it

The paper's two runs, read from its equations 12-13: a non-deformable (rigid) rope
(`hoist.mode` 0), no ground force on the load (eq. 12 has none; `load.ground_level`
is set far below), and q13(t) an assumed function with every velocity zero at t = 0.
Both runs lift the load "from the ground" ("in that case, the load lies on the
ground"), so q13(0) is the height of the run's static boom tip above the centre of the
load lying on the ground: {g(runs['I']['q[13]'][0], 4)} m in case I (loaded tip),
{g(runs['II']['q[13]'][0], 4)} m in case II (unloaded tip; `paper_rope_length`). The winch starts as a velocity step
(`hoist.max_accel` 100 m/s2, `drive.time_constant` 5 ms: the hoist speed is reached in
about 25 ms (to 1 %), a step against the 0.9 Hz bearing and 3.8 Hz boom modes) and runs on for
the {PAPER_DURATION:g} s simulated. 3 t at the paper's slew 0, which is the model's
slew {math.degrees(PAPER_SLEW):g} deg: the boom over the right side of the carrier, over S1 and S3
(section "The paper's slew 0 and support numbering" decides it), boom {g(runs['I']['q[15]'][0], 3)} m at
{g(math.degrees(runs['I']['q[12]'][0]), 3)} deg (`truck_crane.scenarios.paper_case`, files
`scenarios/paper_case1.toml`, `paper_case2.toml`).

- Paper case I (rope tight, force = weight): the load hangs in static equilibrium
  (`load.lift_case` 1).
- Paper case II (rope not tight, force zero): "initial conditions defined for the value
  of the load weight mQ = 0 t", which the paper itself calls an impact load:
  `load.lift_case` 4, the crane starts in its static state without the load and the
  load acts from t = 0.
- q8 is compared as the paper measures it, from the unloaded boom
  (`boom.dip_vertical_paper` = q8 minus q8 of the static state without the load); q7
  and q14 are absolute. "Amplitude" is max - min, as in the paper.

**Calibrated** (`python -m truck_crane.calibration`, least squares on case I only):
the four case I numbers q8 max, q8 min, q14 max, q14 min, with three unknowns —
{fitted} (`boom.EI_horizontal` follows as twice EI_v) and the paper run's hoist speed,
which the paper does not state: fitted {g(PAPER_HOIST_SPEED, 3)} m/s, inside the
range {lo:g}-{hi:g} m/s the fit was allowed. All three are **effective values of the
paper's idealization**, fitted together with its start: the step puts several times
the hook load into the rigid rope at t = 0; section "What the calibration fitted" shows
that rope force, the same fit with a physically bounded start, and what the
stiffnesses stand for. **Predicted** (not fitted, not retuned): all of case II, all of
q7, the supports and the ratios. Paper values are typed in from the paper; model
values are computed by this run.

{md_table(["coordinate", "case", "", "paper", "model", "model/paper - 1", "role"], rows)}

The targets (case I calibrated within 10 %; case II predicted):

{md_table(["target", "paper", "model", "model/paper - 1", "tolerance", "met", "role"], trows)}

{"All targets are met" if not unmet else "Not met: " + "; ".join(unmet)}{edge_note}. {"They are" if unmet else "The case II numbers are"} reported as they come out; no parameter was moved to reach them.
The predicted case II peak q8 comes out {pct(targets['q8 max, case II']['error'])} from the paper's. Its
first peak is the half period of the 0.9 Hz mode in which the load on the boom and the
tilting bearing move in series, together with the 3.9 Hz boom mode and the load sway;
section "Paper case II mode by mode" takes it apart. The parameters damp the slow mode at
{100 * light['zeta_default']:.1f} % of critical (inside the 2-5 % of the modal damping
table, section "Natural frequencies"). How much case II depends on that damping:
the whole procedure repeated (calibration on case I, then case II predicted) with the
bearing mode at {100 * light['zeta']:.1f} % (`bearing.damping_ratio` =
{g(light['bearing_ratio'], 3)}; fitted EI_v {g(light['fit']['boom.EI_vertical'], 3)} N m2, c14
{g(light['fit']['bearing.stiffness'], 3)} N m/rad, hoist speed {g(light['fit']['hoist_speed'], 3)} m/s):

{md_table(["target", "paper", "model", "error", f"model, bearing mode at {100 * light['zeta']:.1f} %", "error", "tolerance"], lrows)}

The paper's case II depends visibly on a damping the paper does not state (compare the
two error columns); the defaults keep the 2-5 % bound for a slewing bearing rather
than a value chosen to meet the targets.
The model's case II minimum of q14
({g(model['II']['q[14]']['min'], 3)} deg) and its starting value, the unloaded tilt
({g(float(np.degrees(runs['II']['q[14]'][0])), 3)} deg), differ from the paper's
0.01837 deg: the unloaded crane's balance (boom against counterweight) is estimated,
not calibrated, and case II's own numbers are not used for fitting (section "Paper case II mode by mode" runs the
variant balanced to the paper's unloaded tilt).

Slack/tight ratios (case II over case I), as the paper states them:

{md_table(["coordinate", "paper max ratio", "model max ratio", "paper ampl. ratio", "model ampl. ratio"], ratios)}

The extremes come from the first second after the start: the same runs over 3 s and
8 s change the q8 and q14 maxima and minima of both cases by at most
{100 * spread:.2g} % (the winch runs throughout, so no stop time enters).

### 1.2 The physical lift beside it

The model's physical lifts at the paper's slew 0 (`table1_case` with `slew.angle_start` =
{g(PAPER_SLEW, 4)} rad; elastic rope, EA = {g(PARAMETERS['hoist.rope_EA'].value)} N per rope, winch
ramped to {HOIST_SPEED} m/s at `hoist.max_accel` from {HOIST_START} s to {HOIST_STOP} s; case I:
`load.lift_case` 1, load hanging; case II: `load.lift_case` 3, the load standing on
the ground with a slack rope that the winch takes up), the same quantities:

{md_table(["quantity", "paper", "paper's idealization (model)", "physical lift (model)"], prow)}

They differ because the physical lift loads the crane gradually: the elastic rope's
force rises over about 0.7 s while the load is still on the ground, slow against the
boom and bearing modes, so the peak rope force is {g(phi_phys, 3)} times the static hook load
(in line with EN 13001-2's phi2, section "Slack-rope dynamic factor"). In the paper's
idealization the whole weight acts at once on the unloaded crane and the rigid rope
passes the velocity step on undiminished: after its first output the rigid rope's force
peaks at {g(phi_paper2, 3)} times the hook load in case II (at t = 0 the step itself puts
{g(float(runs['II']['rope.force'][0]) / w_hook, 3)} times the hook load in the rope, case I {g(float(runs['I']['rope.force'][0]) / w_hook, 3)}: section
"What the calibration fitted"). The paper's factor of about 2 on q8
belongs to that idealization; a real slack-rope lift at a usual winch speed does not
reach it (see "Slack-rope dynamic factor" for the speeds at which it would).

{chr(10).join(figs)}
"""
    return Section("table1", "Paper Table 1 on its own terms, and the physical lift", md, numbers,
                   time.perf_counter() - t0)


def section_deflection(ctx: Context) -> Section:
    t0 = time.perf_counter()
    paper, phys = paper_runs(ctx), table1_runs(ctx)
    slew = ctx.run("slew_90", slew_90(duration=durations(ctx)["slew"]))
    cases = (("tight lift (case I)", "paper's idealization", paper["I"]),
             ("slack lift (case II)", "paper's idealization (impact load)", paper["II"]),
             ("tight lift (case I)", "physical lift, lift case 1", phys["I"]),
             ("slack lift (case II)", "physical lift, lift case 3", phys["II"]),
             ("slewing", "slew_90", slew))
    rows, numbers = [], {}
    for label, run, r in cases:
        ratio = 1.0 / float(r["boom.dip_vertical_paper"].max())
        numbers[f"{label}, {run}"] = ratio
        rows.append([label, run, g(PAPER_L_OVER_DEFLECTION[label], 3), g(ratio, 3),
                     g(float(r["boom.dip_vertical_paper"].max() * r["q[15]"][0]) * 1e3, 4)])
    md = f"""The tip deflects by q8 L in the luffing plane (parabolic elastic line); the paper
measures q8 from the unloaded boom, so its boom length over the largest tip deflection
is 1 / max q8 with q8 from that zero (`boom.dip_vertical_paper`). Slewing:
`truck_crane.scenarios.slew_90` (90 deg at 1.5 rpm with the 3 t load hanging,
{durations(ctx)['slew']:g} s).

{md_table(["paper's run", "model run", "paper L / max deflection", "model L / max deflection", "model max tip deflection from the unloaded boom [mm]"], rows)}

The paper's case I value follows from the calibrated q8 maximum; all others are
predictions.
"""
    return Section("deflection", "Boom length over dynamic tip deflection", md, numbers, time.perf_counter() - t0)


def section_rigid_rope(ctx: Context) -> Section:
    t0 = time.perf_counter()
    runs = table1_runs(ctx)
    d = durations(ctx)["table1"]
    rigid = ctx.run("table1_case1_rigid_paper_slew",
                    table1_case(1, duration=d, **{"hoist.mode": 0, "slew.angle_start": PAPER_SLEW}))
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
(`hoist.mode` 2, the default: k = n^2 EA / (n l_u + l_dead)), same winch profile, both
at the paper's slew 0 (the boom over the side, as the physical lifts of section 1.2).

{md_table(["output", "rigid max", "elastic max", "elastic/rigid - 1", "rigid ampl.", "elastic ampl."], rows)}

What changes in case 1: with a rigid rope the winch acceleration is passed to the
load and the structure at once; the elastic rope adds the hook-rope mode, so the rope
force overshoots and rings at the rope frequency, and the boom and bearing see that
ringing (the differences above). With the lead line in the boom plane
(`hoist.drum_y` = 0, fleet angle within 2 deg over its whole range) neither rope loads
the boom sideways; q7 comes from the structure's asymmetry about the boom plane (these
runs are at the paper's slew 0, the boom over the side: section "What drives q7").

Slack rope on the ground (lift cases 2 and 3): a rigid rope cannot go slack, so the
model refuses `hoist.mode` 0 there and allows it where the load hangs (cases 1 and 4,
the latter the paper's impact load of section 1). The elastic rope does the physical
slack lift in one run: the winch reels in the slack at full speed, the rope tightens
with the winch at speed and the load is jerked off the ground. The peak rope force is
then {g(phi3, 4)} times the static hook load (at {HOIST_SPEED} m/s), which is the dynamic
factor examined in its own section.

{fig_md}
"""
    return Section("rope", "Elastic rope against the paper's rigid rope", md, numbers, time.perf_counter() - t0)
