"""Slack-rope dynamic factor against EN 13001-2's phi2 = phi2min + beta2 v_h."""
from __future__ import annotations

import math
import time

import matplotlib.pyplot as plt
import numpy as np

from truck_crane.api import Profile, Scenario
from truck_crane.forces import rope_stiffness
from truck_crane.model import I_LU
from truck_crane.scenarios import HOIST_START, table1_case
from truck_crane.stability import rated_load, static_state

from .context import Context, Section, g, md_table
from .references import EN13001_BETA2, EN13001_HC_DELTA, EN13001_PHI2MIN_HD1

HOISTING_CLASS_RULE = (
    "The hoisting class is taken from the characteristic vertical displacement delta of the hoist load, "
    "i.e. the static displacement of the load when its weight is taken up, from the elastic deformation "
    "of the crane structure and the rope: HC1 for delta >= 0.8 m, HC2 for 0.3 <= delta < 0.8 m, HC3 for "
    "0.15 <= delta < 0.3 m, HC4 for delta < 0.15 m. These limits are the rule this report applies; they "
    "are not quoted from the standard's clause, so check them against EN 13001-2 before relying on "
    "the class.")


def hoisting_class(delta: float) -> str:
    for hc, lim in EN13001_HC_DELTA:
        if delta >= lim:
            return hc
    return EN13001_HC_DELTA[-1][0]


def characteristic_displacement(params: dict, mass: float) -> dict:
    """Static vertical displacement of the load when ``mass`` is taken up [m]:
    boom-tip drop (boom, bearing, chassis, supports) plus the rope's elastic stretch."""
    _, x0, _ = static_state(dict(params, **{"load.mass": 0.0}))
    model, x1, _ = static_state(dict(params, **{"load.mass": mass}))
    z = []
    for x in (x0, x1):
        _, d = model.evaluate(x, np.zeros(14), diagnostics=True)
        z.append(float(d["r"][13, 2]))
    v = model.par
    k, _ = rope_stiffness(x1[I_LU], model.falls, v["hoist.rope_EA"], v["hoist.dead_length"])
    structure = z[0] - z[1]
    rope = mass * v["environment.gravity"] / k
    return {"structure": structure, "rope": rope, "delta": structure + rope, "rope_k": k}


def slack_lift(v_h: float, accel: float, tau: float, tail: float = 3.5, interval: float = 0.005) -> Scenario:
    """Lift case 3 at winch speed v_h with slack enough that the winch is at speed first."""
    slack = 0.02 + v_h * v_h / (2 * accel) + v_h * (0.5 + 5 * tau)
    # tail: the winch must also take up the structure's deflection under the load
    # (about 0.2 m at 3 t, validation section) before the load leaves the ground
    duration = round(HOIST_START + slack / v_h + 0.25 / v_h + tail, 1)
    params = dict(table1_case(3).parameters, **{"hoist.initial_slack": slack})
    return Scenario(f"slack_lift_{v_h:g}", params,
                    {"hoist.speed_cmd": Profile.pulse(HOIST_START, duration, v_h)},
                    duration=duration, output_interval=interval)


def section_dynamic_factor(ctx: Context) -> Section:
    t0 = time.perf_counter()
    speeds = (0.25, 0.5) if ctx.short else (0.05, 0.1, 0.2, 0.3, 0.4, 0.5)
    base = table1_case(3).parameters
    from truck_crane.parameters import resolve_parameters
    v = resolve_parameters(base)
    w = (v["load.mass"] + v["load.hook_mass"]) * v["environment.gravity"]
    rows, phis, at_speed = [], [], []
    for vh in speeds:
        sc = slack_lift(vh, v["hoist.max_accel"], v["drive.time_constant"],
                        *((1.5, 0.01) if ctx.short else (2.5, 0.01)))
        r = ctx.run(sc.name, sc)
        tight = np.flatnonzero((r["time"] > HOIST_START) & (r["rope.force"] > 0.0))
        i = int(tight[0])
        winch = -np.gradient(r["hoist.rope_unstretched"], r["time"])
        if r["load.on_ground"][-1]:
            raise RuntimeError(f"slack lift at {vh} m/s: the load has not left the ground by the end of the run")
        phi = float(r["rope.force"].max() / w)
        phis.append(phi)
        at_speed.append(float(winch[i]))
        rows.append([g(vh, 3), g(sc.parameters["hoist.initial_slack"], 3), g(r["time"][i], 4),
                     g(winch[i], 3), g(r["rope.force"].max() / 1e3, 4), g(phi, 4)])
    # hoisting class from the characteristic displacement at the rated load of this configuration
    m_rated = rated_load(base)
    disp_rated = characteristic_displacement(base, m_rated)
    disp_3t = characteristic_displacement(base, v["load.mass"])
    hc = hoisting_class(disp_rated["delta"])
    en = {c: [EN13001_PHI2MIN_HD1[c] + EN13001_BETA2[c] * s for s in speeds] for c in EN13001_BETA2}
    vv = np.linspace(0, max(speeds) * 1.05, 50)
    fig, ax = plt.subplots(figsize=(6.4, 4))
    for c in EN13001_BETA2:
        ax.plot(vv, EN13001_PHI2MIN_HD1[c] + EN13001_BETA2[c] * vv, lw=2.2 if c == hc else 0.9,
                label=f"EN 13001-2 {c} (HD1){'  <- derived class' if c == hc else ''}")
    ax.plot(speeds, phis, "ko-", label="model: peak rope force / hook weight")
    ax.set_xlabel("hoisting speed v_h [m/s]")
    ax.set_ylabel("dynamic factor")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig_md = ctx.save(fig, "dynamic_factor")
    cmp_rows = [[g(s, 3), g(p, 4)] + [g(en[c][i], 3) for c in EN13001_BETA2]
                + [f"{100 * (p / en[hc][i] - 1):+.1f} %"] for i, (s, p) in enumerate(zip(speeds, phis))]
    numbers = {"speeds": list(speeds), "phi": phis, "winch_speed_at_tightening": at_speed,
               "rated_load_kg": m_rated, "delta_rated": disp_rated, "delta_3t": disp_3t, "hoisting_class": hc,
               "phi2_class": en[hc]}
    md = f"""Lift case 3 (load on the ground, rope slack), 3 t, winch speeds {', '.join(g(s, 3) for s in speeds)}
m/s. The initial slack `hoist.initial_slack` is chosen per speed (0.02 m + v^2 / (2 a) + v (0.5 s + 5 tau))
so that the winch has run at full speed for about half a second when the rope tightens.
Dynamic factor = peak rope force / static hook load (load + hook block, {g(w / 1e3, 4)} kN).

{md_table(["v_h [m/s]", "slack [m]", "rope tight at [s]", "winch speed then [m/s]", "peak rope force [kN]", "dynamic factor"], rows)}

**Hoisting class.** {HOISTING_CLASS_RULE}

Model's characteristic displacement at the rated load of the Table 1 configuration
({g(m_rated, 4)} kg, 85 % of the static tipping load): boom-tip drop
{g(1e3 * disp_rated['structure'], 4)} mm + rope stretch {g(1e3 * disp_rated['rope'], 4)} mm
(k = {g(disp_rated['rope_k'], 4)} N/m at the hook) = **delta = {g(1e3 * disp_rated['delta'], 4)} mm -> {hc}**
(at 3 t: delta = {g(1e3 * disp_3t['delta'], 4)} mm, class {hoisting_class(disp_3t['delta'])}).
EN 13001-2 constants (typed in, HD1): beta2 = {EN13001_BETA2} s/m, phi2min = {EN13001_PHI2MIN_HD1}.

{md_table(["v_h [m/s]", "model"] + [f"EN {c}" for c in EN13001_BETA2] + [f"model / EN {hc} - 1"], cmp_rows)}

Reading: the model's slack-rope factor grows with the speed at which the rope is
snatched taut, as the linear phi2 law does; the model's slope between the lowest and
highest speed is {g((phis[-1] - phis[0]) / (speeds[-1] - speeds[0]), 3)} s/m against
beta2 = {EN13001_BETA2[hc]} s/m for {hc}. The model lies above the {hc} line at
{', '.join(g(s, 3) for s, p, e in zip(speeds, phis, en[hc]) if p > e) or 'no'} m/s. HD1 means the
winch reaches full speed without a creep stage, which is what these runs do (the rope
tightens with the winch at full speed).

{fig_md}
"""
    return Section("dynamic_factor", "Slack-rope dynamic factor against EN 13001-2", md, numbers,
                   time.perf_counter() - t0)
