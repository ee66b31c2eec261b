"""Energy balance over a run with every drive (hoist, slew, luff, telescope)."""
from __future__ import annotations

import time

import matplotlib.pyplot as plt
import numpy as np

from truck_crane.api import Profile, Scenario

from .context import Context, Section, g, md_table


def all_drives(duration: float) -> Scenario:
    """Hoist up, slew, luff down, telescope out, hoist down, slew back: phases scaled to duration."""
    s = duration / 60.0
    P = lambda a, b, v, ramp=0.1: Profile.pulse(a * s, b * s, v, ramp=ramp)  # noqa: E731
    return Scenario("energy_all_drives", {"load.mass": 3000.0},
                    {"hoist.speed_cmd": Profile((0, 1 * s, 1 * s + 0.1, 6 * s, 6 * s + 0.1, 42 * s, 42 * s + 0.1, 46 * s, 46 * s + 0.1),
                                                (0, 0, 0.25, 0.25, 0, 0, -0.25, -0.25, 0)),
                     "slew.speed_cmd": Profile((0, 8 * s, 8 * s + 1, 20 * s, 20 * s + 1, 48 * s, 48 * s + 1, 56 * s, 56 * s + 1),
                                               (0, 0, 0.1, 0.1, 0, 0, -0.15, -0.15, 0)),
                     "luff.speed_cmd": P(22, 30, -0.02, 0.3),
                     "telescope.speed_cmd": P(32, 40, 0.3, 0.3)},
                    duration=duration, output_interval=0.01,
                    description="All drives: hoist, slew, luff, telescope, with a 3 t load")


def section_energy(ctx: Context) -> Section:
    t0 = time.perf_counter()
    duration = 12.0 if ctx.short else 60.0
    r = ctx.run("energy", all_drives(duration))
    T, V = r["energy.kinetic"], r["energy.potential"]
    D, W = r["energy.dissipated"], r["energy.input"]
    E0 = T[0] + V[0]
    res = T + V + D - W - E0
    w_scale = float(np.abs(W).max())
    rel = float(np.abs(res).max() / w_scale)
    fig, axs = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
    axs[0].plot(r["time"], (T) / 1e3, label="T")
    axs[0].plot(r["time"], (V - V[0]) / 1e3, label="V - V(0)")
    axs[0].plot(r["time"], D / 1e3, label="dissipated D")
    axs[0].plot(r["time"], W / 1e3, label="input work W")
    axs[0].set_ylabel("energy [kJ]")
    axs[0].legend(fontsize=8)
    axs[1].plot(r["time"], res / w_scale)
    axs[1].set_ylabel("(T+V+D-W-E0) / max|W|")
    axs[1].set_xlabel("t [s]")
    for a in axs:
        a.grid(alpha=0.3)
    fig_md = ctx.save(fig, "energy_balance")
    numbers = {"duration": duration, "max_abs_residual_J": float(np.abs(res).max()), "max_abs_input_J": w_scale,
               "residual_over_input": rel, "final": {"T": float(T[-1]), "V_minus_V0": float(V[-1] - V[0]),
                                                     "D": float(D[-1]), "W": float(W[-1])}}
    rows = [["kinetic T (end)", g(T[-1] / 1e3)], ["potential V - V(0) (end)", g((V[-1] - V[0]) / 1e3)],
            ["dissipated D (end)", g(D[-1] / 1e3)], ["input work W (end)", g(W[-1] / 1e3)],
            ["max |W| over the run", g(w_scale / 1e3)],
            ["max |T + V + D - W - E0|", g(np.abs(res).max() / 1e3)]]
    md = f"""A {duration:g} s run with a 3 t load and all four drives in turn: hoist up, slew,
luff down, telescope out, hoist down, slew back (`crane_report.energy.all_drives`).
T, V, D and W are the model's outputs `energy.kinetic`, `energy.potential`,
`energy.dissipated` and `energy.input` (the latter two integrated with the state).

{md_table(["quantity", "kJ"], rows)}

**Residual: max |T + V + D - W - E0| / max |W| = {g(rel, 3)}** (E0 = T + V at t = 0).

{fig_md}
"""
    return Section("energy", "Energy balance with all drives", md, numbers, time.perf_counter() - t0)
