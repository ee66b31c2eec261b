"""Paper case II mode by mode: why the model's q8 does not double under the impact load
while its q14 does (truck_crane.load_modes), how robust that is to the estimated
parameters, and the readings of the paper's equations that were checked."""
from __future__ import annotations

import math
import time

import numpy as np

from truck_crane.api import run_scenario
from truck_crane.calibration import calibrate, stiffness_overrides
from truck_crane.load_modes import impact_load_modes, linear_impact_response, modal_parts
from truck_crane.model import G_ORIGIN, G_TIP, CraneModel
from truck_crane.parameters import PARAMETERS
from truck_crane.statics import initial_state, unloaded_static_state
from truck_crane.scenarios import paper_case

from .context import Context, Section, g, md_table
from .references import PAPER_TABLE1
from .table1 import pct, paper_runs, paper_targets

T_LINEAR = np.arange(0.0, 5.0 + 1e-9, 0.001)
# parameter variants (not recalibrated): how the linear peak factors depend on estimates
VARIANTS = (("shipped parameters", {}),
            ("boom sections 0.5 x mass", {"boom.base_mass": 900.0, "boom.middle_mass": 550.0, "boom.fly_mass": 350.0}),
            ("boom sections 1.5 x mass", {"boom.base_mass": 2700.0, "boom.middle_mass": 1650.0, "boom.fly_mass": 1050.0}),
            ("boom sections 0.1 x mass, no head mass", {"boom.base_mass": 180.0, "boom.middle_mass": 110.0,
                                                        "boom.fly_mass": 70.0, "boom.head_mass": 0.0}),
            ("c14 x 0.5", {"bearing.stiffness": 0.5}), ("c14 x 2", {"bearing.stiffness": 2.0}),
            ("EI_v x 0.5", {"boom.EI_vertical": 0.5}), ("EI_v x 2", {"boom.EI_vertical": 2.0}),
            ("counterweight 5 t", {"counterweight.mass": 5000.0}),
            ("chassis beams 100 x stiffer, ground 10 x", {"chassis.front_beam_EI": 100.0, "chassis.rear_beam_EI": 100.0,
                                                         "chassis.long_beam_EI": 100.0, "ground.stiffness": 10.0}),
            ("rope 3 m (load pendulum 0.29 Hz)", {"hoist.rope_length_start": 3.0}),
            ("no structural damping", {"chassis.damping_ratio": 0.0, "bearing.damping_ratio": 0.0,
                                       "boom.damping_ratio": 0.0}))
RELATIVE = {"bearing.stiffness", "boom.EI_vertical", "chassis.front_beam_EI", "chassis.rear_beam_EI",
            "chassis.long_beam_EI", "ground.stiffness"}
# deg: paper case II q14 minimum = where its case II starts, the tilt without the load
PAPER_TILT_UNLOADED = PAPER_TABLE1["q[14]"]["II"]["min"]


def _variant(base: dict, over: dict) -> dict:
    p = dict(base)
    for k, v in over.items():
        if k in RELATIVE:
            p[k] = v * base.get(k, PARAMETERS[k].value)
        else:
            p[k] = v
    return p


def _peak_factors(modes: dict) -> dict:
    c = list(modes["coords"])
    i8, i14 = c.index(8), c.index(14)
    y = linear_impact_response(modes, T_LINEAR)
    slow = int(np.argmax(modes["share"][i8]))
    below = modes["omega"] < 0.5 * modes["omega"][slow]       # the load-sway modes
    return {"q8": float(y[:, i8].max() / modes["static"][i8]), "q14": float(y[:, i14].max() / modes["static"][i14]),
            "sway8": float(modes["share"][i8, below].sum()),
            "t8": float(T_LINEAR[y[:, i8].argmax()]), "share8": float(modes["share"][i8].max()),
            "share14": float(modes["share"][i14, modes["share"][i8].argmax()])}


def _lead_line_share(params: dict) -> float:
    """Normal-to-boom component of the lead-line pull W/n (tip to drum) over that of the
    hook load's weight, at the loaded static state: what an elastic-rope lead line would
    add to the boom's bending (the paper's eq. 12 has no rope force on the boom)."""
    m = CraneModel(dict(params, **{"load.lift_case": 1}), backend="python")
    x, _ = initial_state(m)
    r, _, _ = m.eom.generators(x[:18], np.zeros(18), m.p)
    tip, origin, R = r[G_TIP], r[G_ORIGIN], r[1:4].T
    foot = origin + R @ np.array([m.par["boom.foot_x"], 0.0, m.par["boom.foot_z"]])
    drum = origin + R @ m.drum
    axis = (tip - foot) / np.linalg.norm(tip - foot)
    lead = (drum - tip) / np.linalg.norm(drum - tip)
    normal_lead = np.linalg.norm(lead - (lead @ axis) * axis) / m.falls
    down = np.array([0.0, 0.0, -1.0])
    normal_weight = np.linalg.norm(down - (down @ axis) * axis)
    return float(normal_lead / normal_weight)


def balanced_counterweight(log=print) -> dict:
    """Counterweight lever set so that the unloaded crane tilts the paper's 0.01837 deg
    (alternating with the case I calibration until both hold), then case II predicted."""
    from scipy.optimize import brentq
    base = paper_case(1).parameters
    v = None
    ei, c14 = PARAMETERS["boom.EI_vertical"].value, PARAMETERS["bearing.stiffness"].value
    target = math.radians(PAPER_TILT_UNLOADED)
    x_cw = PARAMETERS["counterweight.x"].value
    for _ in range(3):
        def tilt(x):
            p = dict(base, **stiffness_overrides(ei, c14), **{"counterweight.x": x})
            return unloaded_static_state(CraneModel(p, backend="python"))[0][14] - target
        x_cw = brentq(tilt, -6.0, -1.0, xtol=1e-5)
        fit = calibrate(base={"counterweight.x": x_cw}, log=lambda *a: None)
        ei, c14, v = fit["boom.EI_vertical"], fit["bearing.stiffness"], fit["hoist_speed"]
    over = dict(stiffness_overrides(ei, c14), **{"counterweight.x": x_cw})
    runs = {c: run_scenario(paper_case(i, v, **over)) for i, c in ((1, "I"), (2, "II"))}
    log(f"  balanced counterweight at x' = {x_cw:.3f} m: EI_v {ei:.4g}, c14 {c14:.4g}, v {v:.3f}")
    return {"counterweight.x": x_cw, "EI_v": ei, "c14": c14, "hoist_speed": v, "targets": paper_targets(runs)}


def section_impact_modes(ctx: Context) -> Section:
    t0 = time.perf_counter()
    base = paper_case(2).parameters
    modes = impact_load_modes(base)
    c = list(modes["coords"])
    i8, i14 = c.index(8), c.index(14)
    runs = paper_runs(ctx)
    run2 = runs["II"]
    k8 = int(run2["boom.dip_vertical_paper"].argmax())
    k14, k14min = int(run2["q[14]"].argmax()), int(run2["q[14]"].argmin())
    parts8, parts14 = modal_parts(modes, run2, 8, k8), modal_parts(modes, run2, 14, k14)
    parts14min = modal_parts(modes, run2, 14, k14min)
    quiet = ctx.run("paper_case2_no_hoist", paper_case(2, 0.0))
    lin = _peak_factors(modes)
    sim8 = float(quiet["boom.dip_vertical_paper"].max() / modes["static"][i8])
    sim14 = float((quiet["q[14]"].max() - modes["unloaded"][14]) / modes["static"][i14])
    full8 = float(run2["boom.dip_vertical_paper"][k8] / modes["static"][i8])
    full14 = float((run2["q[14]"][k14] - modes["unloaded"][14]) / modes["static"][i14])
    rows, table = [], []
    for i, w in enumerate(modes["omega"]):
        s8, s14 = modes["share"][i8, i], modes["share"][i14, i]
        if max(abs(s8), abs(s14), abs(parts8[i]), abs(parts14[i]), abs(parts14min[i])) < 0.005:
            continue
        z = modes["zeta"][i]
        pf = 1 + math.exp(-z * math.pi / math.sqrt(1 - z * z))
        entry = {"hz": w / (2 * math.pi), "zeta": z, "share_q8": s8, "share_q14": s14, "peak_factor": pf,
                 "q8_at_q8_peak": parts8[i], "q14_at_q14_peak": parts14[i], "q14_at_q14_min": parts14min[i]}
        table.append(entry)
        rows.append([g(entry["hz"], 3), f"{100 * z:.2f} %", f"{s8:+.3f}", f"{s14:+.3f}", f"{pf:.3f}",
                     f"{parts8[i]:+.3f}", f"{parts14[i]:+.3f}", f"{parts14min[i]:+.3f}"])
    # the paper's own factors: case II peak over the static deflection (case I mean
    # from the unloaded zero: q8 from 0, q14 from its case II start)
    p8, p14 = PAPER_TABLE1["q[8]"], PAPER_TABLE1["q[14]"]
    paper_static8 = (p8["I"]["max"] + p8["I"]["min"]) / 2
    paper_static14 = (p14["I"]["max"] + p14["I"]["min"]) / 2 - p14["II"]["min"]
    paper_f8 = p8["II"]["max"] / paper_static8
    paper_f14 = (p14["II"]["max"] - p14["II"]["min"]) / paper_static14
    run1 = runs["I"]["boom.dip_vertical_paper"]
    mean_over_static = float((run1.max() + run1.min()) / 2 / modes["static"][i8])
    vrows, variants = [], {}
    for label, over in VARIANTS:
        f = _peak_factors(impact_load_modes(_variant(base, over)))
        variants[label] = f
        vrows.append([label, f"{f['share8']:.3f}", f"{f['q8']:.3f}", f"{f['q14']:.3f}"])
    slow = int(np.argmax(modes["share"][i8]))
    zs = modes["zeta"][slow]
    slow_pf = 1 + math.exp(-zs * math.pi / math.sqrt(1 - zs * zs))
    rest8 = float(parts8.sum() - parts8[slow])
    sway_hz = float(modes["omega"][modes["omega"] < 0.5 * modes["omega"][slow]].max() / (2 * math.pi))
    shipped_t = paper_targets(runs)
    lo8 = min(f["q8"] for f in variants.values())
    hi8 = max(f["q8"] for k, f in variants.items() if k != "no structural damping")
    lead = _lead_line_share(base)
    bal = balanced_counterweight(ctx.log)
    brows = [[k, g(t["paper"], 4), g(t["model"], 4), f"{100 * t['error']:+.1f} %", f"{100 * t['tolerance']:.0f} %",
              "yes" if t["met"] else "**no**"] for k, t in bal["targets"].items() if k.endswith("II") or "II/I" in k]
    numbers = {"static_q8": float(modes["static"][i8]), "static_q14_deg": math.degrees(modes["static"][i14]),
               "modes": table, "linear_peak_factor": lin, "no_hoist_peak_factor": {"q8": sim8, "q14": sim14},
               "case2_peak_factor": {"q8": full8, "q14": full14}, "paper_peak_factor": {"q8": paper_f8, "q14": paper_f14},
               "model_case1_mean_over_static_q8": mean_over_static,
               "variants": variants, "lead_line_normal_over_weight": lead, "balanced_counterweight": bal}
    amp8, amp14 = "q8 amplitude ratio II/I", "q14 amplitude ratio II/I"
    md = f"""Why the predicted case II comes out low on q8 and high on q14 (section 1.1): the impact
load taken apart mode by mode (`truck_crane.load_modes`). Linearized about the unloaded
static state (where case II starts), the hook load is a step force whose static answer
is the loaded-minus-unloaded static deflection: q8 {g(modes['static'][i8], 4)} rad, q14
{g(math.degrees(modes['static'][i14]), 4)} deg (paper: {g(paper_static8, 4)} rad and
{g(paper_static14, 4)} deg, the mean of its case I from its unloaded zero). That deflection
splits over the modes (K phi = omega^2 M phi, "share" = the mode's part of it); each part
answers the step as a damped oscillator that peaks at the "peak factor" after half a
period. The last three columns take the model's own case II run (hoist velocity step
included) apart at its q8 peak (t = {run2['time'][k8]:.2f} s), its q14 peak
(t = {run2['time'][k14]:.2f} s) and its q14 minimum (t = {run2['time'][k14min]:.2f} s), in
fractions of each static deflection:

{md_table(["mode [Hz]", "damping", "share of q8", "share of q14", "peak factor", "q8 at its case II peak", "q14 at its case II peak", "q14 at its case II minimum"], rows)}

Peak over static deflection (case II):

{md_table(["", "q8", "q14"], [
        ["paper (case II peak / case I mean, from the unloaded zero)", f"{paper_f8:.3f}", f"{paper_f14:.3f}"],
        ["model, case II as run (hoist velocity step)", f"{full8:.3f}", f"{full14:.3f}"],
        ["model, impact load alone (hoist at rest), simulated", f"{sim8:.3f}", f"{sim14:.3f}"],
        ["model, impact load alone, sum of the modal step responses", f"{lin['q8']:.3f}", f"{lin['q14']:.3f}"]])}

The linear modal sum and the simulation agree (last two rows), so the table explains
the run. The paper's static deflection is read as the mean of its case I; the model's
case I mean lies {100 * (mean_over_static - 1):.1f} % above its own static deflection (the hoist step's
oscillation is not symmetric), and if the paper's did the same its q8 factor would be
{paper_f8 * mean_over_static:.2f}. The structural reason q8 comes out low: only {100 * lin['share8']:.0f} % of the static q8 lies in the
{g(table[[e['share_q8'] for e in table].index(max(e['share_q8'] for e in table))]['hz'], 3)} Hz mode
(the load on the boom and the tilting bearing in series), while q14 has
{100 * lin['share14']:.0f} % there. That mode alone can give q8 at most
{lin['share8'] * slow_pf:.2f} times its static value ({100 * lin['share8']:.0f} % times the mode's peak factor
{slow_pf:.3f}); the other {100 * (1 - lin['share8']):.0f} % of q8 lies in the boom modes and the
load sway, which would have to double at the same instant: at the run's q8 peak they
give {rest8:.2f} of the static q8 instead of {2 * (1 - lin['share8']):.2f} (the {g(sway_hz, 2)} Hz sway has hardly started, the
boom modes are off their peaks). The hoist step adds little to the slow mode at its peak: its impulse
excites each mode as sin(omega t), which passes zero at the half period where the step
response peaks. The paper's q8 doubles ({paper_f8:.2f}) and its q14 does not
({paper_f14:.2f}): its numbers imply the split the other way round. Which masses
and inertias give the paper's split the paper does not state (its parameter table is
not in the text); in this model the split is not sensitive to the estimated ones
(linear impact-load factors, not recalibrated):

{md_table(["variant", "share of q8 in the slow mode", "q8 peak factor", "q14 peak factor"], vrows)}

Within ±50 % of the boom and counterweight masses, a factor 2 on either stiffness,
a much stiffer chassis and ground or a shorter pendulum, q8's factor stays
{lo8:.2f}-{hi8:.2f}. Even a boom of a tenth of its mass keeps
{100 * (1 - variants['boom sections 0.1 x mass, no head mass']['share8']):.0f} % of q8 outside the slow mode,
{100 * variants['boom sections 0.1 x mass, no head mass']['sway8']:.1f} % of it in the load sway (shipped: {100 * lin['sway8']:.1f} %): the
load hangs on a rigid rope, so the part of the static deflection that moves it sideways
(tilt and bending swing the tip horizontally) can only follow through the {g(sway_hz, 2)} Hz
pendulum. The paper's {paper_f8:.2f} needs q8's static deflection in one lightly damped
mode, which this crane does not give (undamped, the modes beat up to the value in the
last row, but only seconds later).

Readings of the paper's equations checked for a structural difference:
- Rope force on the boom. The paper's eq. 12 puts the rope drive force on q13 only
  (Q13 = Fp13 - F13); with the non-deformable rope the load acts on the boom through
  the kinematics (load point = tip + q13 times the rope direction), as in the model's
  rigid rope. The lead line back to the winch is internal to the upper structure (tip
  and drum both on it), so it cannot tilt the bearing; its pull normal to the boom is
  {100 * lead:.1f} % of the load weight's (one fall's pull, nearly along the boom), too little to move q8's split.
- Boom: clamped to the stand, elastic line y = q8 z^2 / L in both planes (paper eq. 3),
  q8 the chord angle from the unloaded axis, q12 an assumed function (no luffing
  cylinder compliance): as in the model.
- Counterweight balance. The paper's case II q14 minimum, {PAPER_TILT_UNLOADED:g} deg, is where its
  case II starts: the tilt of the crane without the load, a static number. The model's
  unloaded tilt is {g(math.degrees(modes['unloaded'][14]), 3)} deg. Setting the counterweight's
  lever so that the unloaded crane tilts {PAPER_TILT_UNLOADED:g} deg (`counterweight.x`
  {g(bal['counterweight.x'], 4)} m instead of the estimated -2.2 m) and recalibrating on case I
  (EI_v {g(bal['EI_v'], 3)} N m2, c14 {g(bal['c14'], 3)} N m/rad, hoist {g(bal['hoist_speed'], 3)} m/s) predicts:

{md_table(["target", "paper", "model", "error", "tolerance", "met"], brows)}

  It moves the q8 amplitude ratio to {pct(bal['targets'][amp8]['error'])} (shipped
  {pct(shipped_t[amp8]['error'])}) and the q14 amplitude ratio to {pct(bal['targets'][amp14]['error'])}
  (shipped {pct(shipped_t[amp14]['error'])}): the hoist step swings q14 below its start within the first 0.1 s (the boom mode, last
  column of the first table), while the paper's case II q14 never goes below its start. The defaults keep the estimated
  counterweight: the paper gives no counterweight data, and the one static number that
  would fix it comes from case II's column.
"""
    return Section("impact_modes", "Paper case II mode by mode", md, numbers, time.perf_counter() - t0)
