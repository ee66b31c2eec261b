"""Real-time factor of the TruckCrane FMU under fmpy, and which kernel it runs on.

Usage::

    python bench/bench_fmu.py [--duration 5] [--fmu dist/TruckCrane.fmu]

Builds the FMU through build_fmu.py into a temporary folder (unless --fmu is given),
then, each in a fresh process (pythonfmu binaries must not be unloaded in a process
that keeps running), simulates the Table 1 case 1 hoisting run (hoist 0.25 m/s from
t = 0.5 s) with fmpy.simulate_fmu for 10 ms and 1 ms communication steps and prints
RTF = simulated time / wall time (> 1 is faster than real time). The FMU log line
``truck_crane from ...`` and the kernel the bundled package loads are reported too.
No assertions: figures depend on the machine.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_CHILD = r"""
import json, sys, time
import numpy as np
from fmpy import simulate_fmu
fmu, t_end, h = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
rows = [(0.0, 0.0), (0.5, 0.0), (0.5, 0.25), (t_end, 0.25)]
signal = np.array(rows, dtype=[("time", float), ("hoist.speed_cmd", float)])
wall = time.perf_counter()
res = simulate_fmu(fmu, stop_time=t_end, step_size=h, output_interval=h, input=signal,
                   output=["rope.force", "q[8]"])
wall = time.perf_counter() - wall
print(json.dumps({"wall": wall, "n": len(res), "q8_max": float(np.max(np.abs(res["q[8]"])))}))
sys.stdout.flush()
import os
os._exit(0)          # skip interpreter teardown with the pythonfmu binary loaded
"""


def build(dest: Path) -> Path:
    spec = importlib.util.spec_from_file_location("build_fmu_script", ROOT / "build_fmu.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    if script.main(["--only", "TruckCrane", "--dest", str(dest)]) != 0:
        raise SystemExit("building the TruckCrane FMU failed")
    return dest / "TruckCrane.fmu"


def bundled_library(fmu: Path) -> str:
    import zipfile
    with zipfile.ZipFile(fmu) as zf:
        libs = [n for n in zf.namelist() if "/_native/libcrane_eom-" in n]
    return ", ".join(Path(n).name for n in libs) or "none (Python kernels)"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run")
    ap.add_argument("--fmu", help="an already built TruckCrane.fmu")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        fmu = Path(args.fmu) if args.fmu else build(Path(tmp))
        print(f"# {fmu.name}: bundled native library: {bundled_library(fmu)}")
        print(f"{'h':>8s} {'RTF':>8s} {'wall [s]':>9s}")
        for h in (0.01, 0.001):
            out = subprocess.run([sys.executable, "-c", _CHILD, str(fmu), str(args.duration), str(h)],
                                 capture_output=True, text=True)
            if out.returncode != 0 or not out.stdout.strip():
                print(f"{h:8.3f}  failed: {out.stderr.strip()[-500:]}")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{h:8.3f} {args.duration / r['wall']:8.2f} {r['wall']:9.2f}")


if __name__ == "__main__":
    main()
