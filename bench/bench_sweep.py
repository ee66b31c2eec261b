"""Sweep throughput: a 200-case grid on a LocalCluster of 1 and of 2 workers.

Prints cases per second for each and the speed-up.  Usage::

    python bench/bench_sweep.py [--cases 200] [--lift-duration 1.0]

Each case: static support loads, working radius, tipping load (bisection), and the
slack-rope lift through the TruckCrane FMU (one FMU per worker, reset between cases).
"""
import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmu_src"))

from crane_cosim.fmu_run import ensure_fmu  # noqa: E402
from crane_cosim.sweep import grid_cases, run_sweep  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=200)
    p.add_argument("--lift-duration", type=float, default=1.0, help="simulated lift time per case [s]")
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = p.parse_args(argv)
    # 5 boom lengths x 8 luffing angles x 5 load masses = 200
    grid = {"boom.length_start": [8.0, 10.0, 12.0, 14.0, 16.0],
            "luff.angle_start": [math.radians(a) for a in range(30, 71, 5)][:8],
            "load.mass": [1000.0, 2000.0, 3000.0, 4000.0, 5000.0]}
    cases = grid_cases(grid)[: args.cases]
    fmu = ensure_fmu(None, log=lambda m: print(m, file=sys.stderr))
    rate = {}
    for n in args.workers:
        t0 = time.perf_counter()
        info = []
        run_sweep(cases, fmu, n_workers=n, progress=False, lift_duration=args.lift_duration, info=info)
        wall = time.perf_counter() - t0
        rate[n] = len(cases) / wall
        loads = sorted(i["loads"] for i in info)
        print(f"{n} worker(s): {len(cases)} cases in {wall:.1f} s = {rate[n]:.2f} cases/s "
              f"(FMU loads per worker: {loads})", flush=True)
    if 1 in rate and len(rate) > 1:
        for n in rate:
            if n != 1:
                print(f"speed-up {n} vs 1 worker: {rate[n] / rate[1]:.2f}")


if __name__ == "__main__":
    main()
