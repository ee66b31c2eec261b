"""Memory growth of a host that runs an FMU again and again with fmpy.simulate_fmu.

Prints, per FMU, the resident set size after a warm-up and after N more
``simulate_fmu`` calls (each extracts, instantiates, runs 0.1 s, terminates, frees),
and the growth per call.  Also create/free cycles of one extracted FMU (fmpy's
FMU2Slave instantiate + fmi2FreeInstance, without dlclose) to separate pythonfmu's
own per-instance growth.

    python bench/bench_memory.py [--calls 200] [--dist DIR]
"""
from __future__ import annotations

import argparse
import gc
import importlib.util
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "fmu_src"))


def rss_kb() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def build(dest: Path) -> dict:
    spec = importlib.util.spec_from_file_location("build_fmu_script", ROOT / "build_fmu.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    from crane_cosim.fmu_run import project_modules_kept
    with project_modules_kept():
        assert script.main(["--dest", str(dest)]) == 0
    return {n: dest / f"{n}.fmu" for n in ("TruckCrane", "LuffHydraulics", "CraneController")}


def simulate_growth(fmu: Path, calls: int, warmup: int = 20) -> tuple:
    from fmpy import simulate_fmu
    for _ in range(warmup):
        simulate_fmu(str(fmu), stop_time=0.1, output_interval=0.01)
    gc.collect()
    before = rss_kb()
    for _ in range(calls):
        simulate_fmu(str(fmu), stop_time=0.1, output_interval=0.01)
    gc.collect()
    after = rss_kb()
    return before, after, (after - before) / calls


def instance_growth(fmu: Path, cycles: int, warmup: int = 20) -> tuple:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="m")

    def cycle():
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.terminate()
        slave.fmi2FreeInstance(slave.component)

    for _ in range(warmup):
        cycle()
    gc.collect()
    before = rss_kb()
    for _ in range(cycles):
        cycle()
    gc.collect()
    after = rss_kb()
    return before, after, (after - before) / cycles


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=200)
    parser.add_argument("--dist", help="folder with the three FMUs (default: build them)")
    parser.add_argument("--only", nargs="*", help="FMU names")
    args = parser.parse_args(argv)
    fmus = ({n: Path(args.dist) / f"{n}.fmu" for n in ("TruckCrane", "LuffHydraulics", "CraneController")}
            if args.dist else build(Path(tempfile.mkdtemp())))
    print(f"{'FMU':16} {'what':22} {'RSS before':>11} {'after':>9} {'per call':>10}")
    for name, fmu in fmus.items():
        if args.only and name not in args.only:
            continue
        b, a, per = simulate_growth(fmu, args.calls)
        print(f"{name:16} {'simulate_fmu x' + str(args.calls):22} {b:9d} kB {a:7d} kB {per:7.1f} kB", flush=True)
        b, a, per = instance_growth(fmu, args.calls)
        print(f"{name:16} {'instantiate/free x' + str(args.calls):22} {b:9d} kB {a:7d} kB {per:7.1f} kB", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
