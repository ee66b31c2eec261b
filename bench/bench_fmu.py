"""Real-time factor of the TruckCrane FMU under fmpy.simulate_fmu, and where the time goes.

Usage::

    python bench/bench_fmu.py [--duration 20] [--repeat 3] [--fmu dist/TruckCrane.fmu] [--no-python]

Builds TruckCrane.fmu (unless --fmu is given) and NullCrane.fmu (the same interface and
FMI adapter with no physics, bench/null_crane_slave.py) into a temporary folder. Then,
each in a fresh process (pythonfmu binaries must not be unloaded in a process that
keeps running), it runs the default lift scenario (Table 1 case 1: 3 t, hoist 0.25 m/s
from 0.5 s to 4 s) for ``--duration`` simulated seconds with ``fmpy.simulate_fmu``:
input table of all 14 inputs, fmpy's default recording of every output, for 10 ms and
1 ms communication steps, on

* TruckCrane, native kernel (as shipped),
* TruckCrane, pure-Python kernels (``TRUCK_CRANE_BACKEND=python``),
* NullCrane: the floor that fmpy, pythonfmu and the adapter cost without physics.

RTF = simulated time / wall time (> 1 is faster than real time), with and without the
start-up (extract, instantiate, initialize: static equilibrium included). The start-up
column is timed on its own in a fresh process that imported only fmpy, so it includes
the FMU's first imports (scipy); in the runs the host has imported them already. Each figure is the best of ``--repeat`` fresh runs (the Python kernel:
one run), as the machine's other load only ever slows a run down. No assertions: the
figures depend on the machine.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_CHILD = r"""
import json, sys, time, os
from fmpy import simulate_fmu, read_model_description, extract
from fmpy.fmi2 import FMU2Slave
fmu, t_end, h, what = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
if what != "startup":       # start-up is timed in a process that imported only fmpy
    import dataclasses
    from crane_cosim.fmu_run import input_table, start_values
    from truck_crane.scenarios import table1_case
    scenario = dataclasses.replace(table1_case(1, duration=t_end), output_interval=h)
    signal = input_table(scenario)
    start = start_values(scenario.parameters)
if what == "startup":
    t0 = time.perf_counter()
    md = read_model_description(fmu)
    d = extract(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="a")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    print(json.dumps({"startup": time.perf_counter() - t0}))
else:
    steps = [0]
    def count(t, recorder):
        steps[0] += 1
        if steps[0] == 1:
            first[0] = time.perf_counter()
        return True
    first = [None]
    t0 = time.perf_counter()
    res = simulate_fmu(fmu, stop_time=t_end, step_size=h, output_interval=h, input=signal,
                       start_values=start, step_finished=count)
    t1 = time.perf_counter()
    print(json.dumps({"wall": t1 - t0, "stepping": t1 - first[0], "steps": steps[0],
                      "columns": len(res.dtype.names) - 1, "rows": len(res)}))
sys.stdout.flush()
os._exit(0)          # skip interpreter teardown with the pythonfmu binary loaded
"""


def build(dest: Path) -> tuple[Path, Path]:
    """TruckCrane.fmu (build_fmu.py) and NullCrane.fmu, each built in its own process
    (building imports the slave, which swaps the project modules for staged copies)."""
    for code in (f"import runpy, sys; sys.argv = ['build_fmu.py', '--only', 'TruckCrane', '--dest', {str(dest)!r}];"
                 f" runpy.run_path({str(ROOT / 'build_fmu.py')!r}, run_name='__main__')",
                 f"import sys; sys.path.insert(0, {str(ROOT / 'fmu_src')!r});"
                 "from crane_fmi.builder import build_fmu;"
                 f"build_fmu({str(ROOT / 'bench' / 'null_crane_slave.py')!r}, {str(dest)!r}, quiet=True,"
                 f" project_files=[{str(ROOT / 'fmu_src' / 'crane_fmi')!r}, {str(ROOT / 'fmu_src' / 'truck_crane')!r}])"):
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        if res.returncode != 0:
            raise SystemExit(f"building an FMU failed:\n{res.stderr[-2000:]}")
    return dest / "TruckCrane.fmu", dest / "NullCrane.fmu"


def bundled_library(fmu: Path) -> str:
    import zipfile
    with zipfile.ZipFile(fmu) as zf:
        libs = [n for n in zf.namelist() if "/_native/libcrane_eom-" in n]
    return ", ".join(Path(n).name for n in libs) or "none (Python kernels)"


def child(fmu: Path, duration: float, h: float, what: str, env: dict | None = None) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, str(fmu), str(duration), str(h), what],
                         capture_output=True, text=True, env={**os.environ, "OPENBLAS_NUM_THREADS": "1",
                                                              **(env or {})})
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    if out.returncode != 0 or not lines:
        raise RuntimeError(out.stderr.strip()[-800:])
    return json.loads(lines[-1])


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, Python {platform.python_version()}"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    ap.add_argument("--fmu", help="an already built TruckCrane.fmu (NullCrane is built anyway)")
    ap.add_argument("--no-python", action="store_true", help="skip the pure-Python kernel runs")
    ap.add_argument("--repeat", type=int, default=3, help="fresh runs per figure, best kept (default 3)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        crane, null = build(Path(tmp))
        if args.fmu:
            crane = Path(args.fmu)
        print(f"# machine: {machine()}")
        print(f"# {crane.name}: bundled native library: {bundled_library(crane)}")
        print(f"# scenario: Table 1 case 1 lift, {args.duration:g} s, fmpy.simulate_fmu, "
              "input table, all outputs recorded")
        runs = [("TruckCrane native", crane, {}), ("NullCrane (no physics)", null, {})]
        if not args.no_python:
            runs.insert(1, ("TruckCrane python", crane, {"TRUCK_CRANE_BACKEND": "python"}))
        print(f"{'FMU':24s} {'h [s]':>6s} {'RTF':>7s} {'RTF excl.':>9s} {'us/step':>8s} "
              f"{'wall [s]':>8s} {'start-up':>8s} {'outputs':>7s}")
        print(f"{'':24s} {'':6s} {'':7s} {'start-up':>9s} {'':8s} {'':8s} {'[s]':>8s}")
        for label, fmu, env in runs:
            repeat = 1 if "python" in label else max(args.repeat, 1)
            startup = min(child(fmu, args.duration, 0.01, "startup", env)["startup"] for _ in range(repeat))
            for h in (0.01, 0.001):
                try:
                    rs = [child(fmu, args.duration, h, "run", env) for _ in range(repeat)]
                except RuntimeError as exc:
                    print(f"{label:24s} {h:6.3f}  failed: {exc}")
                    continue
                r = {"wall": min(x["wall"] for x in rs), "stepping": min(x["stepping"] for x in rs),
                     "steps": rs[0]["steps"], "columns": rs[0]["columns"]}
                per_step = r["stepping"] / max(r["steps"] - 1, 1)
                print(f"{label:24s} {h:6.3f} {args.duration / r['wall']:7.1f} "
                      f"{h / per_step:9.1f} {per_step * 1e6:8.1f} {r['wall']:8.2f} "
                      f"{startup:8.3f} {r['columns']:7d}")


if __name__ == "__main__":
    main()
