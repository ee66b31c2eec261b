"""Convergence of the peaks in the RK4 sub-step (solver.max_step 5, 2.5, 1.25, 0.625 ms)."""
from __future__ import annotations

import math
import time

import numpy as np

from truck_crane.scenarios import table1_case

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


def section_convergence(ctx: Context) -> Section:
    t0 = time.perf_counter()
    from .table1 import durations
    d3 = durations(ctx)["table1"]
    forced = () if ctx.short else (0.0002,)
    cols3, rows3, dev3 = _study(ctx, 3, d3, forced)
    cols1, rows1, dev1 = _study(ctx, 1, d3, (), (0.005, 0.0025) if ctx.short else MAX_STEPS)
    numbers = {"case3": {c[0]: {"sub_step": c[1], "peaks": c[2]} for c in cols3}, "case3_dev": dev3,
               "case1": {c[0]: {"sub_step": c[1], "peaks": c[2]} for c in cols1}, "case1_dev": dev1}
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
"""
    return Section("convergence", "Convergence in the sub-step", md, numbers, time.perf_counter() - t0)
