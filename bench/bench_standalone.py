"""The standalone (C only) FMUs in a C host: start-up and real-time factor.

Usage::

    python bench/bench_standalone.py [--duration 20] [--h 0.01] [--repeat 5]

Builds dist-like standalone FMUs into a temporary folder, compiles
bench/standalone_host.c (dlopen, no Python in the process) and runs the default lift
(Table 1 case 1: hoist 0.25 m/s from 0.5 s to 4 s) for ``--duration`` simulated seconds
at ``--h``, reading every Real output after every step, ``--repeat`` times in one
process. Prints instantiate + initialize (static equilibrium, modal damping and
sub-step included) and the real-time factor with and without it, best and median.
No assertions: the figures depend on the machine.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "fmu_src"))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--h", type=float, default=0.01)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cflags", default="", help="extra flags for the FMU build (e.g. -O3), A/B runs")
    args = ap.parse_args(argv)
    from crane_fmi.tables.truck_crane import TABLE
    from crane_standalone import builder
    from fmpy import read_model_description
    import fmpy
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.cflags:
            builder.CFLAGS = builder.CFLAGS + tuple(args.cflags.split())
        fmu = builder.build_all(tmp / "fmus", ["TruckCrane"])[0]
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(tmp / "x")
        so = tmp / "x" / "binaries" / "linux64" / "TruckCrane.so"
        guid = read_model_description(str(fmu)).guid
        host = tmp / "host"
        include = Path(fmpy.__file__).parent / "c-code"
        subprocess.run(["gcc", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(include),
                        str(ROOT / "bench" / "standalone_host.c"), "-o", str(host), "-ldl"], check=True)
        reals = [str(TABLE.value_reference(v.name)) for v in TABLE
                 if v.causality == "output" and v.type == "Real"]
        n = int(round(args.duration / args.h))
        res = subprocess.run([str(host), str(so), guid, (tmp / "x" / "resources").as_uri(), str(n), str(args.h),
                              str(args.repeat), str(TABLE.value_reference("hoist.speed_cmd")), ",".join(reals)],
                             capture_output=True, text=True)
        if res.returncode != 0:
            raise SystemExit(f"the C host failed: {res.stderr.strip()}")
        rows = [tuple(map(float, r)) for r in zip(*[iter(res.stdout.split())] * 2)]
        start = [r[0] for r in rows]
        total = [r[0] + r[1] for r in rows]
        step = [r[1] for r in rows]
        print(f"# TruckCrane standalone in a C host: {args.duration:g} s at h = {args.h:g} s ({n} steps), "
              f"{len(reals)} Real outputs read per step, {args.repeat} runs in one process"
              + (f", extra CFLAGS {args.cflags}" if args.cflags else ""))
        print(f"{'':28s} {'best':>10s} {'median':>10s}")
        print(f"{'instantiate+initialize [ms]':28s} {min(start) * 1e3:10.2f} {statistics.median(start) * 1e3:10.2f}")
        print(f"{'us per step':28s} {min(step) / n * 1e6:10.2f} {statistics.median(step) / n * 1e6:10.2f}")
        print(f"{'RTF incl. start-up':28s} {args.duration / min(total):10.1f} "
              f"{args.duration / statistics.median(total):10.1f}")
        print(f"{'RTF stepping only':28s} {args.duration / min(step):10.1f} "
              f"{args.duration / statistics.median(step):10.1f}")


if __name__ == "__main__":
    main()
