"""Soak run: one simulated hour of cyclic crane work through CraneSimulator or the FMU.

Prints the energy-balance drift (relative to the work put in), the wall time, the
real-time factor and the resident memory every simulated 10 minutes.
    python bench/soak.py [--hours 1.0] [--step 0.01] [--fmu dist/TruckCrane.fmu]

With --fmu the TruckCrane FMU runs under fmpy's FMU2Slave as a master drives it:
setReal of the commands, doStep, getReal of every Real output and getBoolean of every
Boolean output each step (read, not stored, so the host's memory stays out of it).
"""
from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "fmu_src"))

from truck_crane.signals import OUTPUT_INDEX as OI  # noqa: E402
from truck_crane.simulator import CraneSimulator  # noqa: E402

CYCLE = 60.0     # s: hoist up, slew out, luff down a little, and back again


def commands(t: float) -> dict:
    """A 60 s work cycle that returns the crane to where it started."""
    s = t % CYCLE
    sq = lambda a, b, v: v if a <= s < b else 0.0          # noqa: E731
    return {"hoist.speed_cmd": sq(0, 8, 0.2) - sq(30, 38, 0.2),
            "slew.speed_cmd": sq(8, 18, 0.1) - sq(38, 48, 0.1),
            "luff.speed_cmd": -sq(18, 23, 0.02) + sq(48, 53, 0.02)}


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


class FmuSimulator:
    """The few CraneSimulator calls soak() uses, on the TruckCrane FMU (fmpy FMU2Slave)."""

    def __init__(self, fmu: str, parameters: dict):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.reals = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.bools = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Boolean"]
        pos = {v.valueReference: i for i, v in enumerate(
            [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
            + [v for v in md.modelVariables if v.causality == "output" and v.type == "Boolean"])}
        names = [v.name for v in md.modelVariables if v.causality == "output"]
        by_name = {v.name: v.valueReference for v in md.modelVariables}
        self._order = np.array([pos[by_name[n]] for n in names if n in by_name])
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName="soak")
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for name, value in parameters.items():
            self.slave.setReal([self.vr[name]], [value])
        self.slave.exitInitializationMode()
        self.t = 0.0
        self.model = type("M", (), {"eom": type("E", (), {"name": f"FMU {Path(fmu).name}"})})

    def initialize(self):
        pass

    def set_input(self, name, value):
        self.slave.setReal([self.vr[name]], [value])

    def step(self, h):
        self.slave.doStep(self.t, h)
        self.t += h

    def outputs(self):
        values = self.slave.getReal(self.reals) + [float(b) for b in self.slave.getBoolean(self.bools)]
        return np.asarray(values)[self._order]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--step", type=float, default=0.01)
    ap.add_argument("--fmu", help="run the TruckCrane FMU (fmpy FMU2Slave) instead of CraneSimulator")
    a = ap.parse_args()
    sim = FmuSimulator(a.fmu, {"load.mass": 3000.0}) if a.fmu else CraneSimulator({"load.mass": 3000.0})
    sim.initialize()
    o = sim.outputs()
    e0 = o[OI["energy.kinetic"]] + o[OI["energy.potential"]]
    n = int(round(a.hours * 3600 / a.step))
    report_every = int(round(600 / a.step))
    t0 = time.perf_counter()
    worst = 0.0
    print(f"backend {sim.model.eom.name}; {n} steps of {a.step} s")
    for k in range(n):
        for name, v in commands(k * a.step).items():
            sim.set_input(name, v)
        sim.step(a.step)
        o = sim.outputs()
        bal = o[OI["energy.kinetic"]] + o[OI["energy.potential"]] + o[OI["energy.dissipated"]] \
            - o[OI["energy.input"]] - e0
        work = max(abs(o[OI["energy.input"]]), 1.0)
        worst = max(worst, abs(bal) / work)
        if (k + 1) % report_every == 0 or k + 1 == n:
            wall = time.perf_counter() - t0
            print(f"t = {(k + 1) * a.step:7.0f} s  wall {wall:8.1f} s  RTF {(k + 1) * a.step / wall:6.2f}  "
                  f"balance drift / input work {worst:.2e}  input {o[OI['energy.input']]:.4g} J  "
                  f"min support {o[OI['stability.min_support_force']]:.0f} N  RSS {rss_mb():.1f} MB",
                  flush=True)
    assert math.isfinite(worst)
    if a.fmu:
        sys.stdout.flush()
        os._exit(0)          # pythonfmu binaries must not be unloaded at interpreter exit


if __name__ == "__main__":
    main()
