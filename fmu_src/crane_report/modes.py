"""Natural frequencies of the linearized model against single-mode closed forms."""
from __future__ import annotations

import math
import time

import numpy as np
import scipy.linalg

from truck_crane.linearize import damped_modes, dominant_mode, natural_modes
from truck_crane.model import GAP_MID
from truck_crane.simulator import DAMPING_REBUILD, CraneSimulator

from .context import Context, Section, g, md_table

# Decoupling configuration for the closed forms: stiff chassis, bearing and supports,
# rigid rope (the same idealization the single-mode formulas make).
RIGID_CRANE = {"chassis.front_beam_EI": 1e13, "chassis.rear_beam_EI": 1e13, "chassis.long_beam_EI": 1e13,
               "chassis.torsion_stiffness": 1e12, "bearing.stiffness": 1e12,
               "ground.stiffness": 1e10, "outrigger.stiffness": 1e11, "hoist.mode": 0}
# Rigid body on the four supports: everything stiff except the support springs; no load.
RIGID_ON_SUPPORTS = dict(RIGID_CRANE, **{"boom.EI_vertical": 1e12, "boom.EI_horizontal": 1e12,
                                         "load.mass": 0.0, "load.hook_mass": 1.0})
del RIGID_ON_SUPPORTS["ground.stiffness"], RIGID_ON_SUPPORTS["outrigger.stiffness"]

Q_LABEL = {0: "support S0", 1: "support S1", 2: "support S2", 3: "support S3", 4: "front beam",
           5: "rear beam", 6: "long. beam", 7: "boom, slewing plane", 8: "boom, luffing plane",
           9: "load sway in boom plane", 10: "load sway normal to boom plane", 11: "slew",
           12: "luff", 13: "rope / hook", 14: "bearing tilt", 15: "telescope"}


def static(params):
    sim = CraneSimulator(params)
    sim.initialize()
    return sim


def boom_modal_mass(v, L, q12, load_vertical):
    """Single-mode mass of v(z) = q z^2 / L: sum m (z^2/L)^2 over the sections (Gauss),
    plus the head (and, in the luffing plane, the hook load following the tip) at L^2."""
    L0, ls = v["boom.length_min"], v["boom.section_length"]
    e = L - L0
    gauss = [(-math.sqrt(0.6), 5 / 9), (0.0, 8 / 9), (math.sqrt(0.6), 5 / 9)]
    m = 0.0
    for ms, a, b in [(v["boom.base_mass"], 0.0, L0),
                     (v["boom.middle_mass"], L0 - GAP_MID - ls + e / 2, L0 - GAP_MID + e / 2),
                     (v["boom.fly_mass"], L0 - ls + e, L)]:
        c, h = (a + b) / 2, (b - a) / 2
        m += sum(ms * w / 2 * ((c + x * h) ** 2 / L) ** 2 for x, w in gauss)
    m += v["boom.head_mass"] * L * L
    m += load_vertical * (v["load.mass"] + v["load.hook_mass"]) * (L * math.cos(q12)) ** 2
    return m


def _modal_table(model, x):
    w, shapes, coords = natural_modes(model, x)
    _, d = model.evaluate(x, np.zeros(14), diagnostics=True)
    M = d["M"][np.ix_(coords, coords)]
    rows = []
    for i in range(len(w)):
        share = shapes[:, i] * (M @ shapes[:, i])
        k = int(np.argmax(share))
        rows.append((float(w[i] / (2 * math.pi)), int(coords[k]), float(share[k] / share.sum())))
    return rows


PENDULUM = (9, 10)          # load sway: a rigid-body pendulum, no structural damping
STRUCTURAL_RANGE = (0.01, 0.10)
BEARING_RANGE = (0.02, 0.05)
DAMPING_CONFIGS = (("outriggers, 3 t hanging, elastic rope (default)", {}),
                   ("outriggers, paper case I (rigid rope)", {"hoist.mode": 0}),
                   ("tyres, 3 t hanging", {"support.mode": 1}))


def modal_damping(params: dict) -> list[dict]:
    """Damped modes below 100 Hz with their ratio of critical and whether it lies in the
    stated range (structural 1-10 %, bearing mode 2-5 %; load sway not judged)."""
    sim = static(params)
    rows = []
    bearing_seen = False
    for f, z, c, share in damped_modes(sim.model, sim.x):
        if f >= 100.0:
            continue
        if c in PENDULUM:
            kind, rng = "load sway (pendulum)", None
        elif c == 14 and not bearing_seen:
            kind, rng, bearing_seen = "slewing bearing", BEARING_RANGE, True
        else:
            kind, rng = "structural", STRUCTURAL_RANGE
        rows.append({"f": f, "zeta": z, "coordinate": c, "share": share, "kind": kind,
                     "range": rng, "ok": None if rng is None else rng[0] <= z <= rng[1]})
    return rows


def _judged(model, x) -> list[dict]:
    """The modal_damping rows for a simulator's model at state x (its rates zeroed)."""
    x = np.array(x, dtype=float)
    x[18:36] = 0.0
    rows, bearing_seen = [], False
    for f, z, c, share in damped_modes(model, x):
        if f >= 100.0 or c in PENDULUM:
            continue
        kind = "slewing bearing" if c == 14 and not bearing_seen else "structural"
        bearing_seen |= kind == "slewing bearing"
        rng = BEARING_RANGE if kind == "slewing bearing" else STRUCTURAL_RANGE
        rows.append({"f": f, "zeta": z, "coordinate": c, "kind": kind, "ok": rng[0] <= z <= rng[1]})
    return rows


def slew_drift(degrees=(90.0, 180.0), rpm: float = 2.0) -> list[dict]:
    """Modal damping after slewing a 3 t load by ``degrees``: with the damping matrix the
    simulator rebuilt on the way (truck_crane.simulator.DAMPING_REBUILD) and with the
    start configuration's matrix kept."""
    w = rpm * 2 * math.pi / 60
    out = []
    for deg in degrees:
        sim = CraneSimulator({"load.mass": 3000.0})
        sim.initialize()
        c_start = sim.model.C_modal.copy()
        t_end = 0.5 + math.radians(deg) / w
        n = int(round((t_end + 3.0) / 0.01))
        for k in range(n):
            sim.set_input("slew.speed_cmd", w if 0.5 <= k * 0.01 < t_end else 0.0)
            sim.step(0.01)
        rebuilt = _judged(sim.model, sim.x)
        sim.model.C_modal[...] = c_start
        kept = _judged(sim.model, sim.x)
        out.append({"degrees": float(math.degrees(sim.x[11])), "rebuilt": rebuilt, "kept": kept})
    return out


def _drift_row(label, rows):
    st = [r["zeta"] for r in rows if r["kind"] == "structural"]
    b = [r["zeta"] for r in rows if r["kind"] == "slewing bearing"]
    bad = [f"{g(r['f'], 3)} Hz (q{r['coordinate']}) {100 * r['zeta']:.2f} %" for r in rows if not r["ok"]]
    return [label, f"{100 * min(st):.2f}-{100 * max(st):.2f} %", f"{100 * b[0]:.2f} %" if b else "-",
            "; ".join(bad) or "none"]


def _damping_markdown(tables) -> str:
    out = []
    for label, rows in tables.items():
        body = [[i + 1, g(r["f"], 4), f"{100 * r['zeta']:.2f} %", f"q{r['coordinate']} ({Q_LABEL.get(r['coordinate'], '')})",
                 r["kind"], "-" if r["range"] is None else f"{100 * r['range'][0]:g}-{100 * r['range'][1]:g} %",
                 "-" if r["ok"] is None else ("yes" if r["ok"] else "**no**")] for i, r in enumerate(rows)]
        out.append(f"{label}:\n\n" + md_table(["#", "f [Hz]", "damping ratio", "dominant coordinate", "kind",
                                                  "stated range", "in range"], body))
    return "\n\n".join(out)


def section_modes(ctx: Context) -> Section:
    t0 = time.perf_counter()
    comp, numbers = [], {"closed_form": {}}
    # pendulum on the decoupled crane with a stiff boom too; boom on the decoupled crane
    sim_p = static(dict(RIGID_CRANE, **{"boom.EI_vertical": 1e11, "boom.EI_horizontal": 1e11}))
    sim = static(RIGID_CRANE)
    v, x = sim.model.par, sim.x
    L, q12, l = x[15], x[12], x[13]
    grav = v["environment.gravity"]
    cases = [("load pendulum in boom plane (q9)", 9, math.sqrt(grav / l), f"sqrt(g/l), l = q13 = {g(l)} m"),
             ("load pendulum normal to boom plane (q10)", 10, math.sqrt(grav / l), "sqrt(g/l)"),
             ("boom bending, luffing plane (q8)", 8,
              math.sqrt(4 * v["boom.EI_vertical"] / L / boom_modal_mass(v, L, q12, 1)),
              "sqrt(4 EI_v / L / m*), hook load following the tip"),
             ("boom bending, slewing plane (q7)", 7,
              math.sqrt(4 * v["boom.EI_horizontal"] / L / boom_modal_mass(v, L, q12, 0)),
              "sqrt(4 EI_h / L / m*), load not following")]
    for label, c, w_closed, formula in cases:
        s_ = sim_p if c in (9, 10) else sim
        w_model = dominant_mode(s_.model, s_.x, c)
        numbers["closed_form"][label] = {"closed_Hz": w_closed / (2 * math.pi), "model_Hz": w_model / (2 * math.pi),
                                         "rel": w_model / w_closed - 1}
        comp.append([label, formula, g(w_closed / (2 * math.pi), 5), g(w_model / (2 * math.pi), 5),
                     f"{100 * (w_model / w_closed - 1):+.2f} %"])
    # rigid body on the four support springs: heave, roll, pitch
    sim = static(RIGID_ON_SUPPORTS)
    model, xs = sim.model, sim.x
    p = model.p
    names = model.eom.P_NAMES
    xF, xR, b = (p[names.index(n)] for n in ("xF", "xR", "bY"))
    X = np.array([xF, xF, xR, xR])
    Y = np.array([b, -b, b, -b])
    A = -np.column_stack([np.ones(4), Y, -X])          # (heave w, roll, pitch) -> q0..q3
    Tm = np.zeros((18, 3))
    Tm[:4] = A
    _, d = model.evaluate(xs, np.zeros(14), diagnostics=True)
    M3 = Tm.T @ d["M"] @ Tm
    K3 = model.k_sup * A.T @ A
    w3, s3 = scipy.linalg.eigh(K3, M3)
    w3 = np.sqrt(w3)
    w_all, _, _ = natural_modes(model, xs)
    for i, w in enumerate(w3):
        kind = ["heave", "roll", "pitch"][int(np.argmax(np.abs(s3[:, i]) * np.sqrt(np.diag(M3))))]
        nearest = float(w_all[np.argmin(np.abs(w_all - w))])
        label = f"rigid crane on supports, mode {i + 1} (mostly {kind})"
        numbers["closed_form"][label] = {"closed_Hz": w / (2 * math.pi), "model_Hz": nearest / (2 * math.pi),
                                         "rel": nearest / w - 1}
        comp.append([label, "3-DOF plate: K = k A^T A, M = A^T M(q0) A", g(w / (2 * math.pi), 5),
                     g(nearest / (2 * math.pi), 5), f"{100 * (nearest / w - 1):+.2f} %"])
    # the AD-16 crane as built, Table 1 configuration
    sim = static({})
    rows = _modal_table(sim.model, sim.x)
    numbers["ad16_modes_Hz"] = [{"f": f, "coordinate": c, "share": s} for f, c, s in rows]
    spec = [[i + 1, g(f, 4), f"q{c} ({Q_LABEL.get(c, '')})", f"{100 * s:.0f} %"] for i, (f, c, s) in enumerate(rows)]
    damping = {label: modal_damping(p) for label, p in DAMPING_CONFIGS}
    numbers["modal_damping"] = damping
    zs = [r["zeta"] for rows_ in damping.values() for r in rows_ if r["kind"] == "load sway (pendulum)"]
    zst = [r["zeta"] for rows_ in damping.values() for r in rows_ if r["kind"] != "load sway (pendulum)"]
    numbers["pendulum_damping_range"] = [min(zs), max(zs)]
    numbers["structural_damping_range"] = [min(zst), max(zst)]
    sway = f"{100 * min(zs):.2f}-{100 * max(zs):.2f} %"
    drift = slew_drift()
    numbers["slew_drift"] = drift
    drows = []
    for d in drift:
        drows.append(_drift_row(f"after {d['degrees']:.0f} deg, start matrix kept", d["kept"]))
        drows.append(_drift_row(f"after {d['degrees']:.0f} deg, matrix rebuilt (the model)", d["rebuilt"]))
    lim = ", ".join(f"{n} {v}" for n, v in (("slew", f"{math.degrees(DAMPING_REBUILD[0]):g} deg"),
                                             ("luff", f"{math.degrees(DAMPING_REBUILD[1]):g} deg"),
                                             ("hook distance q13", f"{DAMPING_REBUILD[2]:g} m"),
                                             ("boom length", f"{DAMPING_REBUILD[3]:g} m")))
    md = f"""`truck_crane.linearize.natural_modes`: eigenvalues of K q = w^2 M q, with K the
central-difference Jacobian of the generalized forces and M the mass matrix, about the
static state (contacts as they are there).

Closed forms, each against the model's mode with the largest kinetic share in that
coordinate (`dominant_mode`) or, for the support modes, the nearest model frequency.
The pendulum and boom forms are evaluated on a decoupled variant of the crane (stiff
chassis, bearing and ground, rigid rope: {', '.join(f'`{k}`' for k in RIGID_CRANE)};
for the pendulum also a stiff boom, EI = 1e11 N m^2 in both planes) — the idealization
the single-mode formulas make. The support modes use a rigid crane
without load on the four support springs (k = {g(model.k_sup)} N/m each, ground and outrigger
in series); the 3-DOF closed form neglects gravity's geometric stiffness (a few 0.1 %).

{md_table(["mode", "closed form", "closed form [Hz]", "model [Hz]", "model / closed - 1"], comp)}

The AD-16 crane as parametrized (Table 1 configuration, 3 t hanging, elastic rope),
all modes of the free coordinates with the coordinate of the largest kinetic share:

{md_table(["#", "f [Hz]", "dominant coordinate", "its kinetic share"], spec)}

### Modal damping

Damping ratio of every mode below 100 Hz, from the eigenvalues lambda of the damped
first-order linearization about the static state (`truck_crane.linearize.damped_modes`:
zeta = -Re(lambda) / |lambda|), with the coordinate of the largest kinetic share. The
dampers are the ones the model has: the structural damping per mode of chassis, bearing
and boom, and the viscous support (ground and outrigger, or tyre), luffing-cylinder and
rope dampers. The structural damping states one ratio of critical per element group
(`chassis.damping_ratio`, `bearing.damping_ratio`, `boom.damping_ratio`): a mode of the
static state at the start gets each group's ratio in proportion to the share of its
strain energy that group holds (damping matrix C = M Phi diag(2 zeta_i omega_i) Phi^T M
over the mass-normalized modes Phi), so no mode gets more than the largest group ratio
from the structure, whatever its frequency. The values were chosen so that every
structural mode lies within 1-10 % of critical and the slewing-bearing mode within
2-5 %, on outriggers and on tyres: in the three tables below the structural and bearing
modes have {100 * min(zst):.1f}-{100 * max(zst):.1f} %. The load's pendulum (sway) modes are stated apart:
{sway} of critical. They are a rigid-body pendulum that nothing structural damps (air
drag is not modelled; what they have comes from their coupling to the crane), so they
are listed but not judged.

{_damping_markdown(damping)}

The damping matrix belongs to the configuration it was built in: its modes change as
the crane slews, luffs, telescopes or pays out rope. The simulator rebuilds it (from
the state at that moment, rates taken as zero) whenever the configuration has moved
from the last build by more than {lim}; within those every structural mode below
100 Hz was measured at 1.5-6.5 % and the bearing mode at 2.1-2.9 % with all four moved
at once (the load's pendulum modes apart: they have {sway}, as in the tables above).
The matrix is part of the saved FMU state (as the state it was built from), so a
restored state runs on exactly. Slewing 3 t at 2 rpm on outriggers, the ratios at the end
(rates zeroed):

{md_table(["configuration", "structural modes", "bearing mode", "outside 1-10 % / 2-5 %"], drows)}
"""
    return Section("modes", "Natural frequencies", md, numbers, time.perf_counter() - t0)
