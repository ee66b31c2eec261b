"""Soak run: one simulated hour of cyclic crane work through CraneSimulator.

Prints the energy-balance drift (relative to the work put in), the wall time, the
real-time factor and the resident memory every simulated 10 minutes.
    python bench/soak.py [--hours 1.0] [--step 0.01]
"""
from __future__ import annotations

import argparse
import math
import resource
import sys
import time
from pathlib import Path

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--step", type=float, default=0.01)
    a = ap.parse_args()
    sim = CraneSimulator({"load.mass": 3000.0})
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


if __name__ == "__main__":
    main()
