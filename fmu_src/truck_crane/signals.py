"""Input and output signals of the crane model (docs/fmu.md, Variables).

Plain data, no FMI: the FMU's variable table, the docs and the tests are built from
these two tuples. Names are public API.
"""
from __future__ import annotations

from types import SimpleNamespace
from typing import NamedTuple


class Signal(NamedTuple):
    name: str
    unit: str
    description: str
    type: str = "Real"      # "Real" or "Boolean"


INPUTS: tuple[Signal, ...] = (
    Signal("slew.speed_cmd", "rad/s", "Slew speed command (kinematic slew mode)"),
    Signal("slew.torque", "N.m", "Slew drive torque Mp11 (force slew mode)"),
    Signal("luff.speed_cmd", "rad/s", "Luffing speed command, positive raises the boom (kinematic mode)"),
    Signal("luff.cylinder_force", "N", "Luffing cylinder force, positive pushes out (force mode)"),
    Signal("luff.torque", "N.m", "Additional luffing torque Mp12 at the boom foot (force mode)"),
    Signal("hoist.speed_cmd", "m/s", "Winch speed command, positive lifts (kinematic and elastic-rope modes)"),
    Signal("hoist.force", "N", "Rope force on the hook, sum of all falls (force mode)"),
    Signal("telescope.speed_cmd", "m/s", "Telescoping speed command, positive extends (kinematic mode)"),
    Signal("telescope.force", "N", "Telescoping force Fp15 (force mode)"),
    Signal("travel.speed_cmd_x", "m/s", "Carrier travel speed command along x (tyres, kinematic mode)"),
    Signal("travel.speed_cmd_y", "m/s", "Carrier travel speed command along y (tyres, kinematic mode)"),
    Signal("travel.force_x", "N", "Carrier traction force Fp16 along x (tyres, force mode)"),
    Signal("travel.force_y", "N", "Carrier traction force Fp17 along y (tyres, force mode)"),
    Signal("wind.speed", "m/s", "Wind speed acting on load and boom (direction: parameter wind.direction)"),
)

_Q_MEANING = [
    "compression at support S0 (front left), > 0 pressed into the ground",
    "compression at support S1 (front right)", "compression at support S2 (rear left)",
    "compression at support S3 (rear right)", "mid-span deflection of the front chassis beam",
    "mid-span deflection of the rear chassis beam", "mid-span deflection of the longitudinal chassis beam",
    "boom-tip dip angle in the slewing plane", "boom-tip dip angle in the luffing plane",
    "load sway angle in the boom plane", "load sway angle normal to the boom plane",
    "slew angle", "luffing angle", "tip-to-load rope length", "slewing-bearing tilt angle",
    "telescopic boom length", "carrier travel along x", "carrier travel along y"]
_Q_UNIT = ["m"] * 7 + ["rad"] * 6 + ["m", "rad", "m", "m", "m"]
_RATE_UNIT = {"m": "m/s", "rad": "rad/s"}

OUTPUTS: tuple[Signal, ...] = (
    tuple(Signal(f"q[{i}]", _Q_UNIT[i], f"q{i}: {_Q_MEANING[i]}") for i in range(18))
    + tuple(Signal(f"qd[{i}]", _RATE_UNIT[_Q_UNIT[i]], f"Rate of q{i}") for i in range(18))
    + tuple(Signal(f"S{i}.force", "N", f"Vertical load on support S{i} (outrigger or tyre), >= 0") for i in range(4))
    + tuple(Signal(f"S{i}.lifted", "1", f"Support S{i} has lifted off the ground", "Boolean") for i in range(4))
    + (
        Signal("stability.min_support_force", "N", "Smallest of the four support loads"),
        Signal("stability.margin", "1", "Smallest support load over a quarter of the weight the supports carry "
               "(crane and hanging hook load; of a load on the ground only the rope's share): 1 even, 0 at lift-off"),
        Signal("stability.tipped", "1", "Two supports of one side lifted beyond stability.tip_lift (latched)", "Boolean"),
        Signal("rope.force", "N", "Rope force on the hook (sum of all falls)"),
        Signal("rope.slack", "1", "The rope carries no force", "Boolean"),
        Signal("load.x", "m", "Load centre position x (ground frame)"),
        Signal("load.y", "m", "Load centre position y"),
        Signal("load.z", "m", "Load centre position z"),
        Signal("load.on_ground", "1", "The load touches the ground", "Boolean"),
        Signal("boom.tip.x", "m", "Boom tip position x (ground frame)"),
        Signal("boom.tip.y", "m", "Boom tip position y"),
        Signal("boom.tip.z", "m", "Boom tip position z"),
        Signal("boom.deflection_vertical", "m", "Elastic tip deflection in the luffing plane, q8 * L"),
        Signal("boom.deflection_horizontal", "m", "Elastic tip deflection in the slewing plane, q7 * L"),
        Signal("bearing.tilt", "rad", "Tilt angle q14 of the slewing-ring bearing"),
        Signal("bearing.moment", "N.m", "Elastic tilting moment carried by the slewing-ring bearing"),
        Signal("luff.cylinder_length", "m", "Luffing cylinder length between its pivots"),
        Signal("luff.cylinder_velocity", "m/s", "Luffing cylinder extension rate"),
        Signal("luff.cylinder_force_required", "N", "Cylinder force that the luff motion requires (kinematic mode) or applies"),
        Signal("slew.drive_torque", "N.m", "Slew drive torque: reaction in kinematic mode, input in force mode"),
        Signal("luff.drive_torque", "N.m", "Generalized luffing torque at the boom foot supplied by the drive"),
        Signal("hoist.drive_force", "N", "Line pull at the winch drum (rope force / falls)"),
        Signal("telescope.drive_force", "N", "Telescoping drive force: reaction or input"),
        Signal("hoist.rope_unstretched", "m", "Unstretched rope length l_u paid out below the tip (elastic rope; rigid rope: the length the winch paid out, which q13 reaches when taut)"),
        Signal("drive.at_end_stop", "1", "A drive stands at an end stop (luff, telescope or rope limits)", "Boolean"),
        Signal("energy.kinetic", "J", "Kinetic energy T"),
        Signal("energy.potential", "J", "Potential energy V (gravity from z = 0, springs, supports, rope, contact)"),
        Signal("energy.dissipated", "J", "Energy dissipated since t = 0"),
        Signal("energy.input", "J", "Work done on the crane by drives, rope winch and wind since t = 0"),
        Signal("boom.dip_vertical_paper", "rad",
               "Boom-tip dip q8 measured from the unloaded boom (q8 minus q8 in the static state "
               "of the same crane without the load): the paper's q8 of Table 1"),
    )
    + tuple(Signal(f"S{i}.pressure", "Pa", f"Ground bearing pressure under support S{i}: S{i}.force over the pad "
                   "area of the support mode (support.pad_area_outrigger or support.pad_area_tyre)")
            for i in range(4))
    + (
        Signal("ground.pressure_exceeded", "1", "A support's ground pressure is above ground.allowable_pressure",
               "Boolean"),
    )
)

INPUT_INDEX = {s.name: i for i, s in enumerate(INPUTS)}
OUTPUT_INDEX = {s.name: i for i, s in enumerate(OUTPUTS)}


def identifier(name: str) -> str:
    """A signal name as a C and Python identifier: ``q[3]`` -> ``q_3``,
    ``boom.tip.x`` -> ``boom_tip_x``, ``S0.force`` -> ``S0_force``."""
    word = "".join(c if c.isalnum() else "_" for c in name)
    while "__" in word:
        word = word.replace("__", "_")
    return word.strip("_")


def families(signals) -> dict[str, tuple[int, int]]:
    """Signals numbered 0, 1, ... n-1 in one place of their name and adjacent in
    ``signals`` (``S0.force`` .. ``S3.force``), by the identifier of the name without
    the number (``S_force``): (index of the first, n)."""
    groups: dict[str, list[tuple[int, int]]] = {}
    for k, s in enumerate(signals):
        runs = list(_digit_runs(s.name))
        if len(runs) == 1:
            i, j = runs[0]
            groups.setdefault(identifier(s.name[:i] + s.name[j:]), []).append((int(s.name[i:j]), k))
    return {name: (members[0][1], len(members)) for name, members in groups.items()
            if members == [(n, members[0][1] + n) for n in range(len(members))] and len(members) > 1}


def _digit_runs(name: str):
    i = 0
    while i < len(name):
        if name[i].isdigit():
            j = i
            while j < len(name) and name[j].isdigit():
                j += 1
            yield i, j
            i = j
        else:
            i += 1


def _index_namespace(signals):
    """Index of each signal by :func:`identifier` and a slice per :func:`families`
    entry: the names of native_src/crane_output_index.h without their prefix."""
    names = {identifier(s.name): k for k, s in enumerate(signals)}
    slices = {name: slice(first, first + n) for name, (first, n) in families(signals).items()}
    if len(names) != len(signals) or set(names) & set(slices):
        raise ValueError("two signals have the same identifier")
    return SimpleNamespace(**names, **slices)


#: output indices by name (``OUT.S0_force``, ``OUT.S_force`` = slice of S0..S3.force),
#: as ``CRANE_OUT_S0_force`` / ``CRANE_OUT_S_force(i)`` in C
OUT = _index_namespace(OUTPUTS)
