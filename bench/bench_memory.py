"""Memory growth of hosts that create and free an FMU's instances again and again.

Prints, per FMU, the resident set size after a warm-up and after N more cycles, and
the growth per cycle, for

* ``simulate_fmu``: fmpy.simulate_fmu calls (each extracts, instantiates, runs 0.1 s,
  terminates, frees);
* ``python host``: create/free cycles of one extracted FMU in this process (fmpy's
  FMU2Slave: instantiate, initialize, one step, terminate, fmi2FreeInstance, without
  dlclose), pythonfmu's own per-instance growth;
* ``C host``: the same cycles in a C program without Python (tests/cycle_host.c,
  compiled here), which loads libpython through the shim.

    python bench/bench_memory.py [--cycles 5000] [--calls 200] [--dist DIR] [--only NAME ...]
        [--hosts simulate python c]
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


def c_host_growth(fmu: Path, cycles: int, warmup: int = 20) -> tuple:
    """(RSS before, after, kB per cycle) of tests/cycle_host.c's cycles in a child process."""
    import subprocess
    from fmpy import extract, read_model_description
    from truck_crane.native_build import c_compiler
    md = read_model_description(str(fmu))
    unzipped = Path(extract(str(fmu)))
    host = unzipped / "cycle_host"
    subprocess.run([c_compiler(), "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", str(host),
                    str(ROOT / "tests" / "cycle_host.c"), "-ldl"], check=True)
    binary = unzipped / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    out = subprocess.run([str(host), str(binary), (unzipped / "resources").as_uri(), md.guid, str(warmup),
                          str(cycles)], capture_output=True, text=True, timeout=3600)
    if "rss_kb_after=" not in out.stdout:
        raise RuntimeError(f"cycle_host failed (rc {out.returncode}): {out.stderr[-2000:]}")
    if out.returncode != 0:     # the figures are in; the process died at exit (pythonfmu's teardown)
        print(f"warning: cycle_host ended with rc {out.returncode} after its figures: "
              f"{out.stderr.strip()[-300:]}", file=sys.stderr)
    fields = dict(f.split("=") for f in out.stdout.split())
    before, after = int(fields["rss_kb_after_warmup"]), int(fields["rss_kb_after"])
    return before, after, (after - before) / cycles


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
        slave.doStep(0.0, 1e-3)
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
    parser.add_argument("--calls", type=int, default=200, help="simulate_fmu calls")
    parser.add_argument("--cycles", type=int, default=5000, help="create/free cycles per host")
    parser.add_argument("--dist", help="folder with the three FMUs (default: build them)")
    parser.add_argument("--only", nargs="*", help="FMU names")
    parser.add_argument("--hosts", nargs="*", default=["simulate", "python", "c"],
                        choices=["simulate", "python", "c"])
    args = parser.parse_args(argv)
    fmus = ({n: Path(args.dist) / f"{n}.fmu" for n in ("TruckCrane", "LuffHydraulics", "CraneController")}
            if args.dist else build(Path(tempfile.mkdtemp())))
    print(f"{'FMU':16} {'host':28} {'RSS before':>11} {'after':>9} {'per cycle':>10}")
    for name, fmu in fmus.items():
        if args.only and name not in args.only:
            continue
        runs = {"simulate": (f"simulate_fmu x{args.calls}", simulate_growth, args.calls),
                "python": (f"python host x{args.cycles}", instance_growth, args.cycles),
                "c": (f"C host x{args.cycles}", c_host_growth, args.cycles)}
        for host in args.hosts:
            label, measure, n = runs[host]
            b, a, per = measure(fmu, n)
            print(f"{name:16} {label:28} {b:9d} kB {a:7d} kB {per:7.2f} kB", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
