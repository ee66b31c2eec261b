"""A crane and its CraneController coupled in Python, as the Jacobi master couples the
two FMUs (the crane steps with the commands the controller wrote at the previous
communication point): the truck_crane simulator and the crane_parts model directly, no
FMI, for the rated capacity limiter's tests with known answers."""
from __future__ import annotations

import numpy as np

from crane_parts.crane_controller import CraneController, CraneControllerParameters, Profile, PROFILE_NAMES
from truck_crane.signals import OUTPUT_INDEX
from truck_crane.simulator import CraneSimulator

RECORDED = ("q[11]", "q[12]", "q[13]", "q[15]", "rope.force", "load.x", "load.y", "stability.margin",
            "S0.lifted", "S1.lifted", "S2.lifted", "S3.lifted")
COMMANDS = ("hoist_speed", "luff_speed", "slew_speed", "telescope_speed", "utilization", "warning", "cutoff",
            "stability_trip", "limiter_active", "limiter_factor", "rated_load", "measured_load", "radius",
            "min_support_fraction")


def profiles(**values):
    """Four-point profiles by name: ``luff=((t1..t4), (v1..v4))``; the others zero."""
    out = {n: Profile() for n in PROFILE_NAMES}
    for name, (times, vals) in values.items():
        out[name] = Profile(times, vals)
    return out


def lifted(rec: dict) -> list:
    """The supports that lifted off at some time of a run."""
    return [i for i in range(4) if (rec[f"S{i}.lifted"] > 0.5).any()]


def first(rec: dict, name: str):
    """Index of the first communication point where the Boolean ``name`` is true (None if never)."""
    on = rec[name] > 0.5
    return int(on.argmax()) if on.any() else None


def run(crane: dict, controller: CraneControllerParameters, stop: float, h: float = 0.01) -> dict:
    """Arrays over the communication points 0, h, .. stop: the crane outputs
    :data:`RECORDED` and the controller's outputs :data:`COMMANDS` (those it computed
    at that point from the crane outputs there)."""
    sim = CraneSimulator(crane)
    sim.initialize()
    model = CraneController(controller)
    state = model.initial_state()
    n = int(round(stop / h))
    rec = {name: np.empty(n + 1) for name in RECORDED + COMMANDS}
    rec["time"] = h * np.arange(n + 1)
    out = sim.outputs()

    def control(k, step):
        nonlocal state
        state, c = model.update(state, k * h, step, out[OUTPUT_INDEX["q[12]"]], out[OUTPUT_INDEX["qd[11]"]],
                                [out[OUTPUT_INDEX[f"S{i}.force"]] for i in range(4)],
                                out[OUTPUT_INDEX["q[11]"]], out[OUTPUT_INDEX["q[15]"]],
                                out[OUTPUT_INDEX["rope.force"]])
        for name in RECORDED:
            rec[name][k] = out[OUTPUT_INDEX[name]]
        for name in COMMANDS:
            rec[name][k] = float(getattr(c, name))
        return c

    c = control(0, 0.0)
    for k in range(n):
        sim.set_input("hoist.speed_cmd", c.hoist_speed)
        sim.set_input("luff.speed_cmd", c.luff_speed)
        sim.set_input("slew.speed_cmd", c.slew_speed)
        sim.set_input("telescope.speed_cmd", c.telescope_speed)
        sim.step(h)
        out = sim.outputs()
        c = control(k + 1, h)
    return rec
