"""Real-time factor of the TruckCrane FMU under fmpy.simulate_fmu, and where the time goes.

Usage::

    python bench/bench_fmu.py [--duration 20] [--repeat 3] [--fmu dist/TruckCrane.fmu] [--no-python]
                              [--no-peer]

Builds TruckCrane.fmu (unless --fmu is given) and NullCrane.fmu (the same interface and
FMI adapter with no physics, bench/null_crane_slave.py) into a temporary folder. Then,
each in a fresh process (pythonfmu binaries must not be unloaded in a process that
keeps running), it runs the default lift scenario (Table 1 case 1: 3 t, hoist 0.25 m/s
from 0.5 s to 4 s) for ``--duration`` simulated seconds with ``fmpy.simulate_fmu``:
input table of all 14 inputs, fmpy's default recording of every output, for 10 ms and
1 ms communication steps, on

* TruckCrane, native kernel (as shipped: on Linux the C shim runs the steps, its fast
  path), and the same without the fast path (``TRUCK_CRANE_FAST_PATH=0``: every call
  through pythonfmu and the Python slave),
* TruckCrane standalone: the C-only flavour (dist/standalone/TruckCrane.fmu, no Python
  inside), beside the pythonfmu one; its time beyond CFloor is compared with the
  physics' own stepping time (crane_advance alone, times the steps),
* TruckCrane, pure-Python kernels (``TRUCK_CRANE_BACKEND=python``),
* NullCrane: the floor that fmpy, pythonfmu and the adapter cost without physics,
* CFloor: an FMU in C with the same model description and nothing behind its calls
  (bench/host_floor.py): fmpy's own loop alone,
* the peer: DNV's MobileCrane FMU (PyPI package crane-fmu, built here with its own
  component-model builder when that package is installed; otherwise the bench says
  so), on its own default inputs with all its outputs recorded.

RTF = simulated time / wall time (> 1 is faster than real time), with and without the
start-up (extract, instantiate, initialize: static equilibrium included); the last two
columns give the whole call's RTF and the cost of a step in the process's CPU time,
which other work on a shared machine inflates less than wall time. Every run is
a fresh process that imported only fmpy (and so numpy): the input table and start
values come from the parent as files. The start-up column is timed on its own:
extract, instantiate (the FMU's first imports) and initialize; a further run under
``python -X importtime`` breaks the FMU's imports down by package. Each figure is the
best of ``--repeat`` fresh runs (the Python kernel: one run), as the machine's other
load only ever slows a run down; the runs go in rounds over all FMUs, so that a busy
spell of the machine does not fall on one FMU's runs only. Last, one step at 10 ms and
at 1 ms is taken apart call by call (bench/host_floor.py): fmpy's calls, the slave's
Python methods behind them, the native step. No assertions: the figures depend on the
machine.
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

import host_floor

ROOT = Path(__file__).resolve().parent.parent

_CHILD = r"""
import json, sys, time, os
from fmpy import simulate_fmu, read_model_description, extract
from fmpy.fmi2 import FMU2Slave
fmu, t_end, h, what = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
signal = start = None
if what == "run":           # the scenario's input table and start values, made by the parent:
    import numpy as np      # this process imports nothing but fmpy (and numpy with it)
    signal = np.load(sys.argv[5])
    with open(sys.argv[6]) as f:
        start = json.load(f)
if what == "startup":
    mark = lambda phase: print("#phase", phase, file=sys.stderr, flush=True)   # for -X importtime
    t0 = time.perf_counter()
    md = read_model_description(fmu)
    d = extract(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="a")
    t1 = time.perf_counter()
    mark("instantiate")
    s.instantiate()
    t2 = time.perf_counter()
    mark("initialize")
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    t3 = time.perf_counter()
    mark("end")
    print(json.dumps({"startup": t3 - t0, "extract": t1 - t0, "instantiate": t2 - t1,
                      "initialize": t3 - t2}))
else:
    steps = [0]
    def count(t, recorder):
        steps[0] += 1
        if steps[0] == 1:
            first[0], first_cpu[0] = time.perf_counter(), time.process_time()
        return True
    first, first_cpu = [None], [None]
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate_fmu(fmu, stop_time=t_end, step_size=h, output_interval=h, input=signal,
                       start_values=start or {}, step_finished=count)
    t1, c1 = time.perf_counter(), time.process_time()
    print(json.dumps({"wall": t1 - t0, "stepping": t1 - first[0], "steps": steps[0],
                      "cpu": c1 - c0, "cpu_stepping": c1 - first_cpu[0],
                      "columns": len(res.dtype.names) - 1, "rows": len(res),
                      "t_last": float(res["time"][-1])}))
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


def build_standalone(dest: Path) -> Path:
    """The standalone TruckCrane.fmu (C only, no Python inside) in dest/standalone."""
    code = (f"import sys; sys.path.insert(0, {str(ROOT / 'fmu_src')!r});"
            "from crane_standalone.builder import build_all;"
            f"build_all({str(dest / 'standalone')!r}, ['TruckCrane'])")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"building the standalone FMU failed:\n{res.stderr[-2000:]}")
    return dest / "standalone" / "TruckCrane.fmu"


def physics_stepping(duration: float, h: float) -> float:
    """Seconds that crane_advance alone takes for the scenario's steps (the native
    stepper of the Python simulator, called directly: the physics' share of a run)."""
    import time
    sys.path.insert(0, str(ROOT / "fmu_src"))
    from truck_crane import scenarios
    from truck_crane.signals import INPUT_INDEX
    from truck_crane.simulator import CraneSimulator
    sc = scenarios.table1_case(1, duration=duration)
    sim = CraneSimulator(sc.parameters)
    sim.initialize(0.0)
    st = sim._bind_native()
    n = int(round(duration / h))
    profiles = [(INPUT_INDEX[k], p) for k, p in sc.commands.items()]
    total = 0.0
    for k in range(n):
        for i, prof in profiles:
            st.u[i] = prof(k * h)
        t0 = time.perf_counter()
        st.advance(h, sim.sub_step, False)
        total += time.perf_counter() - t0
    return total


_PEER_BUILD = r"""
import pathlib, sys
import crane_fmu
from component_model.model import Model
package = pathlib.Path(crane_fmu.__file__).parent
print(Model.build(script=package / "mobile_crane.py", project_files=[package], dest=sys.argv[1]))
"""


def build_peer(dest: Path) -> tuple[Path | None, str]:
    """DNV's MobileCrane.fmu built from the installed crane-fmu package, or None and why."""
    import importlib.metadata
    try:
        version = importlib.metadata.version("crane-fmu")
    except importlib.metadata.PackageNotFoundError:
        return None, "crane-fmu is not installed (pip install crane-fmu==0.2.0 to compare)"
    res = subprocess.run([sys.executable, "-c", _PEER_BUILD, str(dest)], capture_output=True, text=True)
    fmu = dest / "MobileCrane.fmu"
    if res.returncode != 0 or not fmu.is_file():
        return None, f"crane-fmu {version} is installed, but building MobileCrane.fmu failed: {res.stderr[-600:]}"
    return fmu, f"MobileCrane.fmu built from crane-fmu {version} (DNV; rigid booms, a taut wire)"


def import_breakdown(fmu: Path, env: dict | None = None) -> dict[str, dict[str, float]]:
    """Self time of the imports [s] by top-level package, per start-up phase, from one
    fresh start-up under ``python -X importtime``."""
    out = subprocess.run([sys.executable, "-X", "importtime", "-c", _CHILD, str(fmu), "0", "0", "startup"],
                         capture_output=True, text=True, env=child_env(env))
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip()[-800:])
    phases: dict[str, dict[str, float]] = {}
    phase = "extract"
    for line in out.stderr.splitlines():
        if line.startswith("#phase "):
            phase = line.split()[1]
        elif line.startswith("import time:") and "|" in line and not line.rstrip().endswith("package"):
            self_us, _, name = line[len("import time:"):].split("|")
            top = name.strip().split(".")[0]
            group = phases.setdefault(phase, {})
            group[top] = group.get(top, 0.0) + int(self_us) * 1e-6
    return phases


def bundled_library(fmu: Path) -> str:
    import zipfile
    with zipfile.ZipFile(fmu) as zf:
        libs = [n for n in zf.namelist() if "/_native/libcrane_eom-" in n]
    return ", ".join(Path(n).name for n in libs) or "none (Python kernels)"


def child_env(env: dict | None) -> dict:
    """The children's environment: one BLAS thread."""
    return {**os.environ, "OPENBLAS_NUM_THREADS": "1", **(env or {})}


def scenario_files(dest: Path, duration: float, h: float) -> list[str]:
    """The default lift's input table (.npy) and start values (.json) for a child."""
    import dataclasses
    import numpy as np
    sys.path.insert(0, str(ROOT / "fmu_src"))
    from crane_cosim.fmu_run import input_table, start_values
    from truck_crane.scenarios import table1_case
    scenario = dataclasses.replace(table1_case(1, duration=duration), output_interval=h)
    table, start = dest / f"input-{h:g}.npy", dest / "start.json"
    np.save(table, input_table(scenario))
    start.write_text(json.dumps(start_values(scenario.parameters)))
    return [str(table), str(start)]


def child(fmu: Path, duration: float, h: float, what: str, env: dict | None = None,
          extra: list[str] = ()) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, str(fmu), str(duration), str(h), what, *extra],
                         capture_output=True, text=True, env=child_env(env))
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


def interleaved_runs(runs, duration: float, repeat: int, inputs: dict) -> dict:
    """Best of ``repeat`` fresh runs per (FMU, h) and of the start-ups, taken in rounds over
    all FMUs (the Python kernel: one round), so that the machine's changing load weighs
    on every FMU alike. Returns {label: {"startup": {...}, h: run or error}}."""
    res = {label: {"starts": [], 0.01: [], 0.001: []} for label, *_ in runs}
    for k in range(max(repeat, 1)):
        for label, fmu, env, what in runs:
            if k > 0 and "python" in label:
                continue
            res[label]["starts"].append(child(fmu, duration, 0.01, "startup", env))
            for h in (0.01, 0.001):
                if isinstance(res[label][h], str):
                    continue
                try:
                    r = child(fmu, duration, h, what, env, inputs[h] if what == "run" else [])
                    if abs(r["t_last"] - duration) > 1e-6 * max(duration, 1.0):
                        raise RuntimeError(f"the run stopped at t = {r['t_last']} s, not {duration} s")
                    res[label][h].append(r)
                except RuntimeError as exc:
                    res[label][h] = str(exc)
    out = {}
    for label, r in res.items():
        starts = r["starts"]
        out[label] = {"startup": {key: min(x[key] for x in starts) for key in starts[0]}}
        for h in (0.01, 0.001):
            rs = r[h]
            out[label][h] = rs if isinstance(rs, str) else {
                **{key: min(x[key] for x in rs) for key in ("wall", "stepping", "cpu", "cpu_stepping")},
                "steps": rs[0]["steps"], "columns": rs[0]["columns"]}
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    ap.add_argument("--fmu", help="an already built TruckCrane.fmu (NullCrane is built anyway)")
    ap.add_argument("--no-python", action="store_true", help="skip the pure-Python kernel runs")
    ap.add_argument("--no-peer", action="store_true", help="skip DNV's MobileCrane FMU")
    ap.add_argument("--repeat", type=int, default=3, help="fresh runs per figure, best kept (default 3)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        crane, null = build(Path(tmp))
        if args.fmu:
            crane = Path(args.fmu)
        peer, peer_note = (None, "skipped (--no-peer)") if args.no_peer else build_peer(Path(tmp))
        c_floor, c_floor_note = host_floor.build_c_floor(Path(tmp), crane)
        print(f"# machine: {machine()}")
        print(f"# {crane.name}: bundled native libraries: {bundled_library(crane)}")
        print(f"# scenario: Table 1 case 1 lift, {args.duration:g} s, fmpy.simulate_fmu, "
              "input table, all outputs recorded")
        print(f"# peer: {peer_note}")
        print(f"# host floor: {c_floor_note}")
        standalone = build_standalone(Path(tmp))
        runs = [("TruckCrane native", crane, {}, "run"),
                ("TruckCrane standalone", standalone, {}, "run"),
                ("TruckCrane no fast path", crane, {"TRUCK_CRANE_FAST_PATH": "0"}, "run"),
                ("NullCrane (no physics)", null, {}, "run")]
        if c_floor is not None:
            runs.append(("CFloor (fmpy alone)", c_floor, {}, "run"))
        if not args.no_python:
            runs.insert(1, ("TruckCrane python", crane, {"TRUCK_CRANE_BACKEND": "python"}, "run"))
        if peer is not None:
            runs.append(("MobileCrane (DNV peer)", peer, {}, "peer"))
        print(f"{'FMU':24s} {'h [s]':>6s} {'RTF':>7s} {'RTF excl.':>9s} {'us/step':>8s} "
              f"{'wall [s]':>8s} {'start-up':>8s} {'outputs':>7s} {'RTF':>7s} {'us/step':>8s}")
        print(f"{'':24s} {'':6s} {'':7s} {'start-up':>9s} {'':8s} {'':8s} {'[s]':>8s} {'':7s} "
              f"{'CPU time':>16s}")
        rtf, step_us, cpu_us, startups = {}, {}, {}, {}
        inputs = {h: scenario_files(Path(tmp), args.duration, h) for h in (0.01, 0.001)}
        results = interleaved_runs(runs, args.duration, args.repeat, inputs)
        for label, *_ in runs:
            startups[label] = results[label]["startup"]
            for h in (0.01, 0.001):
                r = results[label][h]
                if isinstance(r, str):
                    print(f"{label:24s} {h:6.3f}  failed: {r}")
                    continue
                per_step = r["stepping"] / max(r["steps"] - 1, 1)
                rtf[label, h] = args.duration / r["wall"]
                step_us[label, h] = per_step * 1e6
                cpu_step = r["cpu_stepping"] / max(r["steps"] - 1, 1)
                cpu_us[label, h] = cpu_step * 1e6
                print(f"{label:24s} {h:6.3f} {rtf[label, h]:7.1f} "
                      f"{h / per_step:9.1f} {per_step * 1e6:8.1f} {r['wall']:8.2f} "
                      f"{startups[label]['startup']:8.3f} {r['columns']:7d} "
                      f"{args.duration / r['cpu']:7.1f} {cpu_step * 1e6:8.1f}")
        for h in (0.01, 0.001):
            ours, floor = step_us.get(("TruckCrane native", h)), step_us.get(("NullCrane (no physics)", h))
            line = f"# h = {h:g} s:"
            if ours and floor:
                line += f" stepping {ours:.1f} us/step = {ours / floor:.2f}x the NullCrane floor's {floor:.1f}"
                cpu_ours, cpu_floor = cpu_us[("TruckCrane native", h)], cpu_us[("NullCrane (no physics)", h)]
                line += f" (CPU time: {cpu_ours:.1f} = {cpu_ours / cpu_floor:.2f}x {cpu_floor:.1f})"
            ours, peer_rtf = rtf.get(("TruckCrane native", h)), rtf.get(("MobileCrane (DNV peer)", h))
            if ours and peer_rtf:
                line += f"; whole-call RTF {ours:.1f} = {ours / peer_rtf:.1f}x the DNV peer's {peer_rtf:.1f}"
            print(line)
        for h in (0.01, 0.001):
            sa, py = rtf.get(("TruckCrane standalone", h)), rtf.get(("TruckCrane native", h))
            sa_wall = args.duration / sa if sa else None
            floor = rtf.get(("CFloor (fmpy alone)", h))
            if sa and py:
                line = f"# h = {h:g} s: standalone whole-call RTF {sa:.1f} = {sa / py:.2f}x the pythonfmu FMU's {py:.1f}"
                if floor:
                    beyond = sa_wall - args.duration / floor
                    physics = physics_stepping(args.duration, h)
                    line += (f"; beyond CFloor {beyond * 1e3:.1f} ms, crane_advance x steps {physics * 1e3:.1f} ms"
                             f" (+10 ms: {'within' if beyond <= physics + 0.010 else 'OVER'})")
                print(line)
        print("start-up in a fresh process that imported only fmpy (and so numpy) [s], best of "
              f"{max(args.repeat, 1)}:")
        print(f"  {'FMU':24s} {'extract':>8s} {'instantiate':>12s} {'initialize':>11s} {'inst.+init.':>12s} {'total':>7s}")
        for label, st in startups.items():
            print(f"  {label:24s} {st['extract']:8.3f} {st['instantiate']:12.3f} {st['initialize']:11.3f} "
                  f"{st['instantiate'] + st['initialize']:12.3f} {st['startup']:7.3f}")
        for label, fmu, env, _ in runs[:1] + runs[-1:] if peer is not None else runs[:1]:
            phases = import_breakdown(fmu, env)
            print(f"imports of {label} by package (python -X importtime, self time summed, one run) [ms]:")
            for phase in ("instantiate", "initialize"):
                groups = sorted(phases.get(phase, {}).items(), key=lambda kv: -kv[1])
                total = sum(v for _, v in groups)
                shown = ", ".join(f"{k} {v * 1e3:.1f}" for k, v in groups[:8] if v >= 2e-4)
                print(f"  {phase:12s} {total * 1e3:6.1f}: {shown or 'none'}")
        parts = {"CFloor (fmpy alone)": c_floor, "NullCrane (no physics)": null, "TruckCrane native": crane,
                 "TruckCrane no fast path": f"{crane}?nofast"}
        parts = {k: v for k, v in parts.items() if v is not None}
        for h in (0.01, 0.001):
            host_floor.print_breakdown(parts, {k: step_us[k, h] for k in parts if (k, h) in step_us}, h,
                                       child_env({}))


if __name__ == "__main__":
    main()
