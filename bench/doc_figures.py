"""The figures the user docs quote, measured on this machine: one source for each.

Usage::

    python bench/doc_figures.py [--repeat 3] [--steps 500] [--out bench/doc_figures.json]

Measures, and prints, then writes to ``--out`` (the file tests/test_docs_figures.py
compares the docs with):

* ``fmu_size_kB``: the size of a fresh ``TruckCrane.fmu`` of each flavour (pythonfmu and
  standalone, built here into a temporary folder), and for the pythonfmu one what its
  archive would be deflated (it is stored: fmpy unzips an FMU at every call);
* ``python_kernel``: CPU time per 10 ms step of the pythonfmu FMU driven by fmpy's
  FMU2Slave (the default lift, Table 1 case 1, every output read after each step), as
  shipped (native kernel, on Linux run by the C shim), with the native kernel but
  without the shim's fast path, and with the pure-Python kernels
  (``TRUCK_CRANE_BACKEND=python``, what runs where the native library does not load);
  each in a fresh process, the rounds taken in turn, best of ``--repeat``; the ratios;
* ``regeneration_s``: wall and CPU time of ``python -m truck_crane.derivation`` (every generated
  file) run in a copy of ``fmu_src``, so the checkout is not written.

Times depend on the machine and on its other load: the ratios are the figures to quote.
No assertions.
"""
from __future__ import annotations

import argparse
import io
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = Path(__file__).resolve().parent / "doc_figures.json"

# one fresh process per measurement: pythonfmu binaries must not be unloaded in a live process
_CHILD = r"""
import json, os, sys, tempfile, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu, steps = sys.argv[1], int(sys.argv[2])
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
reals = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
bools = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Boolean"]
folder = extract(fmu, unzipdir=tempfile.mkdtemp())
slave = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="bench")
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
h, t = 0.01, 0.0
hoist = vr["hoist.speed_cmd"]
cpu, wall = time.process_time(), time.perf_counter()
for k in range(steps):
    slave.setReal([hoist], [0.25 if 0.5 <= t < 4.0 else 0.0])   # the default lift's winch command
    slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    t += h
    slave.getReal(reals)
    slave.getBoolean(bools)
cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
print(json.dumps({"cpu_us_per_step": 1e6 * cpu / steps, "wall_us_per_step": 1e6 * wall / steps}))
sys.stdout.flush()
os._exit(0)          # no interpreter teardown under pythonfmu (docs/internals.md)
"""

KINDS = {"shipped": {}, "no_fast_path": {"TRUCK_CRANE_FAST_PATH": "0"},
         "python_kernel": {"TRUCK_CRANE_BACKEND": "python"}}


def build(dest: Path) -> dict:
    done = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", "TruckCrane", "--dest", str(dest)],
                          capture_output=True, text=True, timeout=900)
    if done.returncode != 0:
        sys.exit(done.stdout + done.stderr)
    return {"pythonfmu": dest / "TruckCrane.fmu", "standalone": dest / "standalone" / "TruckCrane.fmu"}


def deflated_size(path: Path) -> int:
    buf = io.BytesIO()
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            dst.writestr(info.filename, src.read(info), zipfile.ZIP_DEFLATED)
    return buf.tell()


def step_costs(fmu: Path, steps: int, repeat: int) -> dict:
    best: dict = {}
    for _ in range(repeat):                      # rounds over the kinds, so a busy spell hits all
        for kind, env in KINDS.items():
            done = subprocess.run([sys.executable, "-c", _CHILD, str(fmu), str(steps)], capture_output=True,
                                  text=True, timeout=600, env=dict(os.environ, **env))
            if done.returncode != 0:
                sys.exit(f"{kind}: {done.stderr[-2000:]}")
            got = json.loads(done.stdout.strip().splitlines()[-1])
            old = best.get(kind)
            best[kind] = got if old is None else {k: min(old[k], got[k]) for k in got}
    out = {kind: {k: round(v, 1) for k, v in best[kind].items()} for kind in KINDS}
    cpu = {kind: best[kind]["cpu_us_per_step"] for kind in KINDS}
    out["python_over_shipped"] = round(cpu["python_kernel"] / cpu["shipped"], 1)
    out["python_over_no_fast_path"] = round(cpu["python_kernel"] / cpu["no_fast_path"], 1)
    return out


def regeneration_time() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "fmu_src"
        shutil.copytree(ROOT / "fmu_src", copy, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "_native"))
        start, cpu = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        done = subprocess.run([sys.executable, "-m", "truck_crane.derivation"], cwd=copy, capture_output=True,
                              text=True, timeout=900, env=dict(os.environ, PYTHONPATH=str(copy)))
        took, after = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
        if done.returncode != 0:
            sys.exit(done.stderr[-2000:])
    return {"wall": round(took, 1), "cpu": round(after.ru_utime + after.ru_stime - cpu.ru_utime - cpu.ru_stime, 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="fresh runs per figure, best kept (default 3)")
    ap.add_argument("--steps", type=int, default=500, help="10 ms steps per run (default 500: the hoist and after)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"JSON written (default {DEFAULT_OUT.name})")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        fmus = build(Path(tmp))
        sizes = {f: round(p.stat().st_size / 1000) for f, p in fmus.items()}
        sizes["pythonfmu_deflated"] = round(deflated_size(fmus["pythonfmu"]) / 1000)
        print(f"TruckCrane.fmu: pythonfmu {sizes['pythonfmu']} kB (deflated it would be "
              f"{sizes['pythonfmu_deflated']} kB), standalone {sizes['standalone']} kB")
        kernel = step_costs(fmus["pythonfmu"], args.steps, args.repeat)
    for kind in KINDS:
        print(f"{kind:>14}: {kernel[kind]['cpu_us_per_step']:8.1f} us CPU per 10 ms step "
              f"({kernel[kind]['wall_us_per_step']:.1f} us wall)")
    print(f"Python kernel / as shipped: {kernel['python_over_shipped']}x; "
          f"/ native without the fast path: {kernel['python_over_no_fast_path']}x")
    regen = regeneration_time()
    print(f"python -m truck_crane.derivation: {regen['wall']} s ({regen['cpu']} s CPU)")
    figures = {"measured": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()} {platform.system()}, "
               f"Python {platform.python_version()}, {os.cpu_count()} cores (shared with other work)",
               "fmu_size_kB": sizes, "python_kernel": kernel, "regeneration_s": regen}
    args.out.write_text(json.dumps(figures, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
