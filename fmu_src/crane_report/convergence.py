"""Convergence of the peaks in the RK4 sub-step (solver.max_step 5, 2.5, 1.25, 0.625 ms)."""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from truck_crane.scenarios import overload_liftoff, paper_case, table1_case
from truck_crane.simulator import CraneSimulator

from .context import Context, Section, g, md_table, run_with_sub_step, sub_step

KEYS = [("q[7]", 1.0, "rad"), ("q[8]", 1.0, "rad"), ("q[14]", math.degrees(1), "deg"),
        ("rope.force", 1e-3, "kN"), ("S0.force", 1e-3, "kN"), ("S2.force", 1e-3, "kN"),
        ("bearing.moment", 1e-3, "kN.m")]
MAX_STEPS = (0.005, 0.0025, 0.00125, 0.000625)


def _peaks(r):
    return {n: float(s * np.abs(r[n]).max()) for n, s, _ in KEYS}


def _study(ctx, case, duration, forced, max_steps=MAX_STEPS):
    """Peaks per requested max_step (runs shared where the effective sub-step is equal)."""
    cols, by_h = [], {}
    h_default = sub_step(table1_case(case).parameters)
    for ms in max_steps:
        over = {"solver.max_step": ms}
        h = sub_step(dict(table1_case(case).parameters, **over))
        key = round(h, 12)
        if key not in by_h:
            # the default run (same sub-step) is the Table 1 section's run: shared
            name = f"table1_case{case}" if h == h_default else f"conv_case{case}_{key}"
            by_h[key] = _peaks(ctx.run(name, table1_case(case, duration=duration, **over)))
        cols.append((f"max_step {ms * 1e3:g} ms (sub-step {h * 1e3:.3g} ms)", h, by_h[key]))
    for h in forced:
        t0 = time.perf_counter()
        r = run_with_sub_step(table1_case(case, duration=duration), h)
        ctx.log(f"  ran case {case} at forced sub-step {h * 1e3:g} ms in {time.perf_counter() - t0:.1f} s")
        cols.append((f"forced sub-step {h * 1e3:g} ms", h, _peaks(r)))
    ref = cols[-1][2]
    rows = []
    for n, _, u in KEYS:
        rows.append([f"{n} [{u}]"] + [g(c[2][n], 6) for c in cols])
    dev = {c[0]: max(abs(c[2][n] / ref[n] - 1) for n, _, _ in KEYS if ref[n]) for c in cols}
    rows.append(["largest change vs finest"] + [f"{100 * dev[c[0]]:.3f} %" for c in cols])
    return cols, rows, dev


CORNER_KEYS = ("q[8]", "q[14]", "q[0]", "q[13]", "rope.force", "S0.force", "S2.force", "bearing.moment")
# Stiff corners of the allowed parameter range, each in the run that enters the state
# it stiffens: (label, overrides, scenario factory, duration [s], full report only)
CORNERS = (
    ("defaults, slack lift (taut rope, contact release)", {}, lambda **o: table1_case(3, **o), 3.0, False),
    ("hoist.rope_EA = 1e9, slack lift", {"hoist.rope_EA": 1e9}, lambda **o: table1_case(3, **o), 3.0, False),
    ("hoist.rope_EA = 1e9, tight lift", {"hoist.rope_EA": 1e9}, lambda **o: table1_case(1, **o), 3.0, False),
    ("hoist.rope_EA = 1e10 (max), slack lift", {"hoist.rope_EA": 1e10}, lambda **o: table1_case(3, **o), 3.0, True),
    ("load.ground_stiffness = 1e10, partial lift (case 2)", {"load.ground_stiffness": 1e10},
     lambda **o: table1_case(2, **o), 2.0, True),
    ("ground.stiffness 1e10, outrigger.stiffness 1e11 (max), overload lift-off",
     {"ground.stiffness": 1e10, "outrigger.stiffness": 1e11},
     lambda duration, **o: replace(overload_liftoff(duration), parameters={**overload_liftoff().parameters, **o}),
     12.0, True),
    ("tyre.stiffness = 1e9 (max), tight lift on tyres", {"support.mode": 1, "tyre.stiffness": 1e9},
     lambda **o: table1_case(1, **o), 3.0, True),
    ("boom.EI 1e12 (max, both planes), paper case II", {"boom.EI_vertical": 1e12, "boom.EI_horizontal": 1e12},
     lambda **o: paper_case(2, **o), 0.5, True),
    ("bearing.stiffness = 1e12 (max), paper case II, first 50 ms", {"bearing.stiffness": 1e12},
     lambda **o: paper_case(2, **o), 0.05, True),
    ("chassis EI 1e13, torsion 1e12 (max), paper case II, first 50 ms",
     {"chassis.front_beam_EI": 1e13, "chassis.rear_beam_EI": 1e13, "chassis.long_beam_EI": 1e13,
      "chassis.torsion_stiffness": 1e12}, lambda **o: paper_case(2, **o), 0.05, True),
)


def on_sub_step_grid(scenario, h: float):
    """The scenario with its output interval cut to the sub-step h (dividing the run):
    the peaks are then read at every point the integrator computes, the same points
    for a run and its 10x finer reference, whatever phase a coarse output grid would
    meet a fast oscillation at (a stiff rope chatters at 50-150 Hz)."""
    n = max(int(round(scenario.duration / scenario.output_interval)), math.ceil(scenario.duration / h - 1e-9))
    return replace(scenario, output_interval=scenario.duration / n)


def corner_study(label, over, factory, duration, log=print) -> dict:
    """Peaks at the simulator's own sub-step against a reference at a tenth of it, both
    read at every sub-step of the run; and the rope-force peak as the scenario's own
    output grid samples it."""
    sc = factory(duration=duration, **over)
    sim = CraneSimulator(sc.parameters)
    sim.initialize()
    h, cause = sim.sub_step, sim.sub_step_cause
    fine = on_sub_step_grid(sc, h)
    t0 = time.perf_counter()
    a = run_with_sub_step(fine, h)
    t1 = time.perf_counter()
    b = run_with_sub_step(fine, h / 10)
    coarse = run_with_sub_step(sc, h)
    log(f"  corner {label}: sub-step {h * 1e3:.3g} ms in {t1 - t0:.1f} s, reference in {time.perf_counter() - t1:.1f} s")
    dev = {}
    for n in CORNER_KEYS:
        pa, pb = float(np.abs(a[n]).max()), float(np.abs(b[n]).max())
        if pb > 0:
            dev[n] = abs(pa / pb - 1)
    worst = max(dev, key=dev.get)
    rope_peak = float(np.abs(b["rope.force"]).max())
    return {"sub_step": h, "cause": cause, "dev": dev, "worst": worst, "worst_dev": dev[worst],
            "max_dev_without_rope": max(v for k, v in dev.items() if k != "rope.force"),
            "output_interval": sc.output_interval, "rope_peak": rope_peak,
            "rope_peak_on_output_grid": float(np.abs(coarse["rope.force"]).max())}


def section_convergence(ctx: Context) -> Section:
    t0 = time.perf_counter()
    from .table1 import durations
    d3 = durations(ctx)["table1"]
    forced = () if ctx.short else (0.0002,)
    cols3, rows3, dev3 = _study(ctx, 3, d3, forced)
    cols1, rows1, dev1 = _study(ctx, 1, d3, (), (0.005, 0.0025) if ctx.short else MAX_STEPS)
    numbers = {"case3": {c[0]: {"sub_step": c[1], "peaks": c[2]} for c in cols3}, "case3_dev": dev3,
               "case1": {c[0]: {"sub_step": c[1], "peaks": c[2]} for c in cols1}, "case1_dev": dev1}
    corners = {c[0]: corner_study(*c[:4], log=ctx.log) for c in CORNERS if ctx.short is False or not c[4]}
    numbers["corners"] = corners
    crows = [[k, f"{c['sub_step'] * 1e3:.3g}", f"`{c['cause']}`", f"{100 * c['worst_dev']:.2f} % ({c['worst']})",
              f"{100 * c['max_dev_without_rope']:.2f} %",
              f"{c['rope_peak'] / 1e3:.4g} / {c['rope_peak_on_output_grid'] / 1e3:.4g}"] for k, c in corners.items()]
    subs3 = [c[1] for c in cols3[:len(MAX_STEPS)]]
    if len(set(round(h, 12) for h in subs3)) == 1:
        case3_note = (f"with the load on its ground contact the stability bound is {subs3[0] * 1e3:.3g} ms, "
                      "below every requested `solver.max_step`, so all four requested steps run at the "
                      "same sub-step and give identical peaks. To show convergence nonetheless, the run "
                      "is repeated with the sub-step forced below the bound")
    else:
        case3_note = ("the load rests on its ground contact and the rope is slack at the start; the "
                      "requested `solver.max_step` is the active limit here too. The finest column "
                      "forces the sub-step below every requested one")
    md = f"""Peaks (largest absolute value over the run) of key outputs against the sub-step.
The simulator uses RK4 sub-steps of min(`solver.max_step`, 0.8 h_RK4), with h_RK4 the
largest step for which every eigenvalue of the linearized first-order system at the
start lies in RK4's stability region.

**Table 1 case 3** (slack rope; {d3:g} s): {case3_note}
(`crane_report.context.run_with_sub_step`){' — full report only' if ctx.short else ''}.

{md_table(["output"] + [c[0] for c in cols3], rows3)}

**Table 1 case 1** (tight rope, load hanging; {d3:g} s), where `solver.max_step` is the
active limit:

{md_table(["output"] + [c[0] for c in cols1], rows1)}

**Stiff corners of the allowed parameter range.** The sub-step is chosen from every
contact state a run can enter (`truck_crane.substep`): 80 % of RK4's stability
limit over the linearized modes at the start and, for runs that start with the load on
the ground, at the static state with the load hanging on the taut rope; the same for
the hook load's bounce on the rope (at the shortest rope, where it is stiffest) and on
the ground contact, which a lift-off from the ground also resolves (h |lambda| <= 0.35 for
the rope, 0.8 for the contact), not only keeps stable; the rope mode of a hanging load
(h |lambda| <= 0.5) and, under an impact load, the boom and bearing modes (0.5) are
resolved too; a drive's speed follower bounds it too. Each corner is run in the scenario that enters the state it
stiffens, at the sub-step the simulator chooses, against a reference at a tenth of it
(peaks of {", ".join(CORNER_KEYS)}, read at every sub-step of the run, the same
points in both){" — the stiffest corners in the full report only" if ctx.short else ""}:

{md_table(["corner", "sub-step [ms]", "limited by", "largest peak change vs 10x finer", "without rope.force",
           "rope.force peak [kN]: every sub-step / scenario's output grid"], crows)}

The peak of a force is its largest value over time, so it is read at every point the
integrator computes: a stiff rope (EA of 1e9 N and more) on a load that the slack-rope
lift yanks off the ground chatters, going slack and taut again at its own frequency
(50 Hz at 1e9 N, 150 Hz at 1e10 N). On the scenarios' 10 ms output grid (one sample per
period or less) the sampled `rope.force` "peak" depends on the phase at which the grid
meets the chatter, which a change of sub-step moves: that read 5 % between the sub-step
and a 10x finer one at EA = 1e9 N, for a run whose peak had converged. The sub-step
resolves the rope mode (h |lambda| <= 0.35 for a lift-off, 0.5 for a hanging load; the
defaults' rope mode is below both at 5 ms) and, under the impact load of paper case II,
the boom and bearing modes (h |lambda| <= 0.5; at EI = 1e12 N m^2 the boom mode is near
400 Hz). The last column shows how much a coarse
output grid under-reports such a peak: with EA = 1e9 N the slack lift's rope force
reaches {corners["hoist.rope_EA = 1e9, slack lift"]["rope_peak"] / 1e3:.4g} kN, the 10 ms
grid shows {corners["hoist.rope_EA = 1e9, slack lift"]["rope_peak_on_output_grid"] / 1e3:.4g} kN:
who needs such peaks from the FMU sets a communication step that resolves them.
Stiffnesses at the
top of their allowed ranges force sub-steps of microseconds (a beam EI of 1e13 N m^2,
a bearing tilt stiffness of 1e12 N m/rad, a contact damping of 1e9 N s/m); the
simulator then logs one warning naming the parameter and the sub-step.
"""
    return Section("convergence", "Convergence in the sub-step", md, numbers, time.perf_counter() - t0)
