"""Many TruckCrane FMU instances in one process: create, step, free, repeat.

50 instances live at a time; 1000 create/free cycles in all (20 rounds of 50). Prints
the resident memory after each round and checks the instances do not talk to each
other (each carries its own load mass).
    python build_fmu.py && python bench/instances.py [--rounds 20] [--alive 50]
"""
from __future__ import annotations

import argparse
import time
from ctypes import CDLL
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parent.parent


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--fmu", default=str(ROOT / "dist" / "TruckCrane.fmu"))
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--alive", type=int, default=50)
    ap.add_argument("--steps", type=int, default=5)
    a = ap.parse_args()
    md = read_model_description(a.fmu)
    unzipped = extract(a.fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    rows, t0 = [], time.perf_counter()
    for rnd in range(a.rounds):
        alive = []
        for i in range(a.alive):
            s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"c{i}")
            s.instantiate()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.setReal([vr["load.mass"]], [500.0 + 100.0 * i])
            s.exitInitializationMode()
            alive.append(s)
        for k in range(a.steps):
            for s in alive:
                s.setReal([vr["hoist.speed_cmd"]], [0.2])
                s.doStep(k * 0.01, 0.01)
        rope = np.array([s.getReal([vr["rope.force"]])[0] for s in alive])
        masses = 500.0 + 100.0 * np.arange(a.alive)
        # no cross-talk: rope force grows with each instance's own mass
        assert np.all(np.diff(rope) > 0), rope
        for s in alive:
            s.fmi2FreeInstance(s.component)   # not freeInstance: keep the library loaded
        rows.append(rss_mb())
        print(f"round {rnd + 1:3d}: {(rnd + 1) * a.alive:5d} instances created and freed, "
              f"RSS {rows[-1]:.1f} MB, {time.perf_counter() - t0:.1f} s", flush=True)
    growth = rows[-1] - rows[min(2, len(rows) - 1)]
    print(f"memory growth after round 3: {growth:+.1f} MB over {a.rounds * a.alive} create/free cycles; "
          f"rope force per kg at the end: {rope[-1] / masses[-1]:.2f} N/kg")


if __name__ == "__main__":
    main()
