"""What drives q7 (the boom's bending in the slewing plane) in the paper runs: an
experiment that takes the lateral asymmetries out one at a time, and what is left of
the paper's q7 with the adopted reading."""
from __future__ import annotations

import math
import time

from truck_crane.calibration import hook_load
from truck_crane.parameters import PARAMETERS
from truck_crane.scenarios import PAPER_SLEW, paper_case

from .context import Context, Section, g, md_table
from .table1 import pct
from .references import PAPER_TABLE1

SYMMETRIC_UPPER = {"upper.cab_y": 0.0, "upper.drive_y": 0.0}
# the carrier symmetric about the boom plane when the boom is over the side (the plane
# x = 0 through the slewing axis): pads at +-2.25 m, cab and drive unit on the axis
SYMMETRIC_CARRIER = {"support.outrigger_front_x": 2.25, "support.outrigger_rear_x": -2.25,
                     "chassis.cab_x": 0.0, "chassis.drive_x": 0.0}
LEAD = PARAMETERS["hoist.drum_y"].max           # the fleet offset's bound, m
VARIANTS = (("boom over the rear (the model's slew 0), shipped", 0.0, {}),
            ("boom over the rear, upper structure's lateral offsets 0 (cab and drive unit at y' = 0)", 0.0, SYMMETRIC_UPPER),
            ("boom over the rear, only the operator's cab offset (drive unit at y' = 0)", 0.0, {"upper.drive_y": 0.0}),
            ("boom over the rear, only the drive unit's offset (cab at y' = 0)", 0.0, {"upper.cab_y": 0.0}),
            ("boom to the right (the paper's slew 0), shipped", PAPER_SLEW, {}),
            ("boom to the right, upper structure's lateral offsets 0", PAPER_SLEW, SYMMETRIC_UPPER),
            ("boom to the right, lateral offsets 0 and the carrier symmetric about the boom plane", PAPER_SLEW,
             dict(SYMMETRIC_UPPER, **SYMMETRIC_CARRIER)),
            (f"boom to the right, lead line offset hoist.drum_y = {LEAD:g} m (rigid rope)", PAPER_SLEW, {"hoist.drum_y": LEAD}),
            (f"boom to the right, elastic rope (hoist.mode 2), hoist.drum_y = 0", PAPER_SLEW, {"hoist.mode": 2}),
            (f"boom to the right, elastic rope, hoist.drum_y = -{LEAD:g} m", PAPER_SLEW, {"hoist.mode": 2, "hoist.drum_y": -LEAD}),
            (f"boom to the right, elastic rope, hoist.drum_y = +{LEAD:g} m", PAPER_SLEW, {"hoist.mode": 2, "hoist.drum_y": LEAD}))
SHIPPED_REAR, REAR_SYMMETRIC, SHIPPED_SIDE, SIDE_UPPER_SYMMETRIC, SIDE_SYMMETRIC = 0, 1, 4, 5, 6
RIGID_LEAD, ELASTIC = 7, (8, 9, 10)


def q7_runs(ctx: Context) -> list[dict]:
    rows = []
    for label, slew, over in VARIANTS:
        e = {"variant": label}
        for c, name in ((1, "I"), (2, "II")):
            key = (f"paper_case{c}" if slew == PAPER_SLEW else f"paper_case{c}_slew{slew:+.4f}") if not over else None
            sc = paper_case(c, **dict({"slew.angle_start": slew}, **over))
            r = ctx.run(key or f"paper_case{c}_q7_{VARIANTS.index((label, slew, over))}", sc)
            q7 = r["q[7]"]
            e[name] = {"max": float(q7.max()), "min": float(q7.min()), "start": float(q7[0])}
        rows.append(e)
    return rows


def _ratio(d):
    return d["min"] / d["max"] if d["max"] else math.nan


def section_q7(ctx: Context) -> Section:
    t0 = time.perf_counter()
    rows = q7_runs(ctx)
    p7 = PAPER_TABLE1["q[7]"]
    table = [[r["variant"], g(r["I"]["min"], 3), g(r["I"]["max"], 3), g(r["I"]["start"], 2), g(r["II"]["min"], 3),
              g(r["II"]["max"], 3)] for r in rows]
    side, rear = rows[SHIPPED_SIDE], rows[SHIPPED_REAR]
    left = []
    for c in ("I", "II"):
        m, p = side[c], p7[c]
        left.append([c, f"{g(p['min'], 3)} / {g(p['max'], 3)}", f"{g(m['min'], 3)} / {g(m['max'], 3)}",
                     g(p["ampl"], 3), g(m["max"] - m["min"], 3), f"{100 * ((m['max'] - m['min']) / p['ampl'] - 1):+.1f} %",
                     g((p["max"] + p["min"]) / 2, 3), g((m["max"] + m["min"]) / 2, 3), g(p["min"] / p["max"], 3),
                     g(_ratio(m), 3)])
    # the lateral tip force that would move the case I swing's centre to the paper's
    sc = paper_case(1)
    v = sc.parameters
    L = v.get("boom.length_start", PARAMETERS["boom.length_start"].value)
    ei_h = PARAMETERS["boom.EI_horizontal"].value
    k_lat = 4 * ei_h / L ** 3                   # tip stiffness of the parabola mode
    shift = ((p7["I"]["max"] + p7["I"]["min"]) - (side["I"]["max"] + side["I"]["min"])) / 2
    force = abs(k_lat * shift * L)
    falls = PARAMETERS["hoist.falls"].value
    line_pull = hook_load(v) / falls
    fleet = math.degrees(math.asin(min(1.0, force / line_pull)))
    best_ratio = min((_ratio(rows[i]["I"]) for i in ELASTIC), key=lambda x: -abs(x))
    e = rows[ELASTIC[0]]["I"]
    ring = (e["max"] - e["min"]) / (side["I"]["max"] - side["I"]["min"])
    su = rows[SIDE_UPPER_SYMMETRIC]["I"]
    upper_effect = (su["max"] - su["min"]) / (side["I"]["max"] - side["I"]["min"]) - 1
    same = [c for c in ("I", "II") if (abs(side[c]["min"]) > side[c]["max"]) == (abs(p7[c]["min"]) > p7[c]["max"])]
    pattern = (f" and, in case{'s' if len(same) > 1 else ''} {' and '.join(same)}, which of max and |min| is the larger"
               if same else "")
    numbers = {"variants": rows, "lateral_force_for_centre": force, "fleet_angle_deg": fleet, "k_lat": k_lat}
    md = f"""q7 is the chord angle of the boom's bending in the slewing plane (the tip moves
sideways by q7 L). Every lateral asymmetry of the structure about the boom plane feeds
it; the hoist start then swings it. The experiment takes the asymmetries out one at a
time (paper cases I and II as in section 1, at the shipped stiffnesses; q7 in rad,
"start" = q7 of the static state at t = 0):

{md_table(["variant", "I: q7 min", "I: q7 max", "I: start", "II: q7 min", "II: q7 max"], table)}

- In a structure symmetric about the boom plane q7 is identically zero: with the boom
  over the rear and the upper structure's lateral offsets set to 0, |q7| stays below
  {g(max(abs(rows[REAR_SYMMETRIC][c][k]) for c in ('I', 'II') for k in ('min', 'max')), 2)} rad (rounding), and with the boom over
  the side and, in addition, the carrier made symmetric about the boom plane
  (pads at +-2.25 m, carrier cab and drive unit on the slewing axis) below
  {g(max(abs(rows[SIDE_SYMMETRIC][c][k]) for c in ('I', 'II') for k in ('min', 'max')), 2)} rad. The rigid rope and the
  hanging load carry no lateral force of their own: the rigid rope has no lead line at
  all (`hoist.drum_y` acts only through the elastic rope's lead line, and the rigid-rope
  row with the lead point at {LEAD:g} m is the shipped one to the digit).
- With the boom over the rear (the model's slew 0), q7 comes only from the upper
  structure's lateral offsets: the operator's cab at y' = {g(PARAMETERS['upper.cab_y'].value)} m
  ({g(PARAMETERS['upper.cab_mass'].value)} kg) and the crane drive unit at y' = {g(PARAMETERS['upper.drive_y'].value)} m
  ({g(PARAMETERS['upper.drive_mass'].value)} kg), estimates. They put masses beside the boom plane, so the crane's
  response to the hoist start has a lateral part: {g(rear['I']['min'], 2)} / {g(rear['I']['max'], 2)} rad in case I,
  {g(abs(rear['I']['max'] - rear['I']['min']) / p7['I']['ampl'], 2)} of the paper's amplitude.
- With the boom over the side (the adopted reading) the carrier's supports are not
  symmetric about the boom plane (pads {g(PARAMETERS['support.outrigger_front_x'].value)} m ahead of and
  {g(-PARAMETERS['support.outrigger_rear_x'].value)} m behind the slewing axis, the carrier's cab and drive unit
  ahead of it): the chassis pitches under the hoist start, and that pitch is felt by
  the boom as a lateral tilt. q7 then has the paper's size; without the upper
  structure's offsets its case I amplitude changes by {pct(upper_effect)} (row "lateral offsets 0").

What is left of the paper's q7 with the adopted reading (paper / model, rad):

{md_table(["case", "paper min / max", "model min / max", "paper ampl.", "model ampl.", "ampl. error", "paper centre", "model centre", "paper min/max", "model min/max"], left)}

The swing's size is the paper's (amplitude {left[0][5]} in case I, {left[1][5]} in
case II); its centre is not: the paper's case I swing is centred at
{left[0][6]} rad, |min| three times max, the model's at {left[0][7]} rad, nearly
symmetric about the static value (start {g(side['I']['start'], 2)} rad). Moving the model's centre
there statically takes a lateral tip force of {g(force, 2)} N (tip stiffness of the
parabola mode 4 EI_h / L^3 = {g(k_lat, 3)} N/m): {g(100 * force / line_pull, 2)} % of one line's pull
({g(line_pull / 1e3, 3)} kN), a lead line {g(fleet, 2)} deg out of the boom plane, beyond the 2 deg fleet
angle `hoist.drum_y` is bounded by, and a lead line the paper's rigid rope does not
have. With the model's elastic rope (not the paper's) the lead line at +-{LEAD:g} m moves
case I's min/max ratio to at most {g(best_ratio, 3)} (paper {g(p7['I']['min'] / p7['I']['max'], 3)}); the elastic rope also
rings, which makes the case I swing {g(ring, 2)} times the rigid rope's. So the model
reproduces the size of the paper's q7 swing{pattern}, not its offset: that needs a static lateral load or a lateral
asymmetry the paper's text does not give (the cab and drive unit's lateral positions,
a lead line out of the boom plane, the counterweight's lateral position). q7 stays a
prediction; no parameter was moved to reach it.
"""
    return Section("q7", "What drives q7", md, numbers, time.perf_counter() - t0)
