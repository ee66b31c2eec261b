"""Static stability: tipping load against working radius, on outriggers and on tyres."""
from __future__ import annotations

import math
import time

import matplotlib.pyplot as plt
import numpy as np

from truck_crane.stability import RATED_FRACTION, tipping_load, working_radius

from .context import Context, Section, g, md_table

MODES = {0: "outriggers", 1: "tyres"}
SLEWS = {0.0: "over the rear", math.pi / 2: "over the side"}


def section_tipping(ctx: Context) -> Section:
    t0 = time.perf_counter()
    lengths = (12.0,) if ctx.short else (8.0, 12.0, 18.0)
    angles = (30, 50, 70) if ctx.short else (10, 20, 30, 40, 50, 60, 70)
    slews = (0.0,) if ctx.short else (0.0, math.pi / 2)
    data, rows = [], []
    for mode in MODES:
        for slew in slews:
            for L in lengths:
                for a in angles:
                    p = {"support.mode": mode, "boom.length_start": L, "luff.angle_start": math.radians(a),
                         "slew.angle_start": slew}
                    m = tipping_load(p)
                    radius = working_radius(dict(p, **{"load.mass": m if math.isfinite(m) else 0.0}))
                    data.append({"mode": mode, "slew": slew, "L": L, "angle_deg": a, "radius": radius,
                                 "tipping_kg": m, "rated_kg": RATED_FRACTION[mode] * m})
                    rows.append([MODES[mode], SLEWS[slew], g(L, 3), a, g(radius, 3),
                                 g(m / 1e3, 4) if math.isfinite(m) else "> 40", f"{g(RATED_FRACTION[mode] * m / 1e3, 4) if math.isfinite(m) else '-'}"])
    figs = []
    for slew in slews:
        fig, axs = plt.subplots(1, 2, figsize=(9, 3.8), sharey=True)
        for ax, mode in zip(axs, MODES):
            for L in lengths:
                pts = [d for d in data if d["mode"] == mode and d["slew"] == slew and d["L"] == L
                       and math.isfinite(d["tipping_kg"])]
                r = [d["radius"] for d in pts]
                line, = ax.plot(r, [d["tipping_kg"] / 1e3 for d in pts], "o-", label=f"tipping, L = {L:g} m")
                ax.plot(r, [d["rated_kg"] / 1e3 for d in pts], "--", color=line.get_color(),
                        label=f"{100 * RATED_FRACTION[mode]:.0f} % rated, L = {L:g} m")
            ax.set_title(f"on {MODES[mode]}, boom {SLEWS[slew]}")
            ax.set_xlabel("working radius [m]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        axs[0].set_ylabel("load [t]")
        axs[0].set_yscale("log")
        figs.append(ctx.save(fig, f"tipping_{'rear' if slew == 0 else 'side'}"))
    md = f"""`truck_crane.stability.tipping_load`: the largest hook load (load.mass; hook block
extra) for which the static equilibrium with unilateral supports and all elastic
deformations exists without two supports of one side lifted (bisection to 5 kg).
Rated load = {100 * RATED_FRACTION[0]:.0f} % of it on outriggers, {100 * RATED_FRACTION[1]:.0f} % on tyres.
Working radius from the slewing axis to the hanging load at the tipping load.
Boom lengths {', '.join(g(L, 3) for L in lengths)} m, luffing angles {', '.join(str(a) for a in angles)} deg.

{md_table(["support", "boom", "L [m]", "luff [deg]", "radius [m]", "tipping load [t]", "rated [t]"], rows)}

{chr(10).join(figs)}
"""
    def pick(mode, slew, L, a):
        for d in data:
            if (d["mode"], d["slew"], d["L"], d["angle_deg"]) == (mode, slew, L, a):
                return d
    numbers = {"points": data, "table1_config": {MODES[m]: pick(m, 0.0, 12.0, 50) for m in MODES}}
    return Section("tipping", "Static stability: tipping and rated loads", md, numbers, time.perf_counter() - t0)
