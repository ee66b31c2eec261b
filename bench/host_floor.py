"""Where a communication step's time goes under fmpy: the host, pythonfmu, the slave, the C step.

Used by bench/bench_fmu.py:

* :func:`build_c_floor` compiles ``bench/c_floor_fmu.c`` (an FMU in C, no Python, no
  physics) and packs it with TruckCrane's own modelDescription.xml, so that
  ``fmpy.simulate_fmu`` runs the same variables, input table and recording with nothing
  behind the calls: what is left is fmpy's own loop, the floor of any FMU under fmpy.
* :data:`BREAKDOWN_CHILD` (run in a fresh process per FMU) times each call fmpy makes
  per step -- ``fmi2SetReal`` of the 14 inputs, ``fmi2DoStep``, ``fmi2GetReal`` and
  ``fmi2GetBoolean`` of the recorded outputs -- through fmpy's ``FMU2Slave``; for a
  Python FMU also the slave's own Python method on the same instance (what is left is
  ctypes and pythonfmu's C++ to Python call), and for TruckCrane the native
  ``crane_advance`` call alone. With the shim's fast path (TruckCrane on Linux) no
  Python runs behind those calls: the slave's methods are then timed on a second
  instance without it (a path given as ``<fmu>?nofast``: TRUCK_CRANE_FAST_PATH=0).
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def build_c_floor(dest: Path, like: Path) -> tuple[Path | None, str]:
    """CFloor.fmu with ``like``'s model description, or None and why not."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if not sys.platform.startswith("linux") or cc is None:
        return None, "no C floor (needs Linux and a C compiler)"
    with zipfile.ZipFile(like) as zf:
        md = zf.read("modelDescription.xml").decode()
    name = like.stem
    md = md.replace(f'modelIdentifier="{name}"', 'modelIdentifier="CFloor"', 1)
    md = md.replace(f'modelName="{name}"', 'modelName="CFloor"', 1)
    with tempfile.TemporaryDirectory() as tmp:
        lib = Path(tmp) / "CFloor.so"
        res = subprocess.run([cc, "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-std=c99",
                              str(HERE / "c_floor_fmu.c"), "-o", str(lib)], capture_output=True, text=True)
        if res.returncode != 0:
            return None, f"no C floor: compiling c_floor_fmu.c failed: {res.stderr[-400:]}"
        fmu = dest / "CFloor.fmu"
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", md)
            zf.write(lib, "binaries/linux64/CFloor.so")
    return fmu, f"CFloor.fmu: bench/c_floor_fmu.c with {name}'s model description (no Python, no physics)"


BREAKDOWN_CHILD = r"""
import gc, json, os, sys, time
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
h, n, rounds, paths = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4:]
clock = time.perf_counter


class Probe:
    # one FMU instance under fmpy, its Python slave object (if any) and native stepper
    def __init__(self, path, k):
        path, _, mode = path.partition("?")
        if mode == "nofast":
            os.environ["TRUCK_CRANE_FAST_PATH"] = "0"     # read as the instance initializes
        md = read_model_description(path)
        ident = md.coSimulation.modelIdentifier
        before = {id(o) for o in gc.get_objects()}
        self.fmu = s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=ident,
                                 instanceName=f"i{k}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        os.environ.pop("TRUCK_CRANE_FAST_PATH", None)
        var = md.modelVariables
        inputs = [v for v in var if v.causality == "input" and v.type == "Real"]
        self.in_vrs, self.in_val = [v.valueReference for v in inputs], [float(v.start) for v in inputs]
        self.real_vrs = [v.valueReference for v in var if v.causality == "output" and v.type == "Real"]
        self.bool_vrs = [v.valueReference for v in var if v.causality == "output" and v.type == "Boolean"]
        new = [o for o in gc.get_objects() if id(o) not in before and type(o).__name__ == ident
               and hasattr(o, "do_step")]
        self.slave = new[0] if len(new) == 1 else None
        self.stepper = getattr(getattr(self.slave, "simulator", None), "_stepper", None)
        self.sub_step = getattr(getattr(self.slave, "simulator", None), "sub_step", None)
        self.in_shim = bool(getattr(self.slave, "_fast_path", None))
        if self.in_shim:
            # the shim steps this instance: its Python methods or native step, called
            # here, would put the slave out of step with the shim
            self.slave = self.stepper = None
        self.t = 0.0
        self.best = {}

    def fmpy_step(self, acc):
        s = self.fmu
        if self.slave is not None:    # python_step advances the same instance
            self.t = self.slave.time
        c0 = clock(); s.setReal(self.in_vrs, self.in_val)
        c1 = clock(); s.doStep(self.t, h)
        c2 = clock(); s.getReal(self.real_vrs)
        c3 = clock(); s.getBoolean(self.bool_vrs)
        c4 = clock()
        self.t += h
        acc[0] += c1 - c0; acc[1] += c2 - c1; acc[2] += c3 - c2; acc[3] += c4 - c3

    def python_step(self, acc):   # the slave's methods as pythonfmu calls them, same instance
        s = self.slave
        c0 = clock(); s.set_real(self.in_vrs, self.in_val)
        c1 = clock(); ok = s.do_step(s.time, h)
        c2 = clock(); s.get_real(self.real_vrs)
        c3 = clock(); s.get_boolean(self.bool_vrs)
        c4 = clock()
        acc[0] += c1 - c0; acc[1] += c2 - c1; acc[2] += c3 - c2; acc[3] += c4 - c3
        if not ok:
            raise SystemExit("the slave's do_step failed: " + s.first_error)

    def native_step(self, acc):   # crane_advance alone
        c0 = clock(); self.stepper.advance(h, self.sub_step, False)
        acc[0] += clock() - c0

    def measure(self, name, f, k):
        acc = [0.0] * k
        for _ in range(n):
            f(acc)
        old = self.best.get(name)
        self.best[name] = acc if old is None else [min(a, b) for a, b in zip(old, acc)]


probes = [Probe(p, k) for k, p in enumerate(paths)]
for _ in range(rounds):          # rounds interleaved over the FMUs: the machine's load hits all
    for pr in probes:
        pr.measure("fmpy", pr.fmpy_step, 4)
        if pr.slave is not None:
            pr.measure("python", pr.python_step, 4)
        if pr.stepper is not None:
            pr.measure("native", pr.native_step, 1)
out = []
for pr in probes:
    if pr.slave is not None and pr.slave.failed:
        raise SystemExit("the slave failed: " + pr.slave.first_error)
    r = {k: [x / n * 1e6 for x in v] for k, v in pr.best.items()}
    r.update(n_in=len(pr.in_vrs), n_real=len(pr.real_vrs), n_bool=len(pr.bool_vrs))
    r.update(in_shim=pr.in_shim)
    out.append(r)
print(json.dumps(out))
sys.stdout.flush()
os._exit(0)
"""


def breakdown(fmus: list[Path], h: float, env: dict, steps: int = 300, rounds: int = 7) -> list[dict]:
    """The per-call times of :data:`BREAKDOWN_CHILD` for ``fmus`` (one process) at ``h`` [us]."""
    import json
    out = subprocess.run([sys.executable, "-c", BREAKDOWN_CHILD, str(h), str(steps), str(rounds),
                          *map(str, fmus)], capture_output=True, text=True, env=env)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("[")]
    if out.returncode != 0 or not lines:
        raise RuntimeError(out.stderr.strip()[-800:] or out.stdout.strip()[-800:])
    return json.loads(lines[-1])


def print_breakdown(fmus: dict[str, Path], per_step: dict, h: float, env: dict) -> None:
    """Print the calls of one step at ``h`` for the FMUs of ``fmus`` (label -> path; the
    C floor first, NullCrane second); ``per_step[label]`` is the FMU's whole step under
    simulate_fmu [us], where measured."""
    calls = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal", "fmi2GetBoolean")
    try:
        rows = dict(zip(fmus, breakdown(list(fmus.values()), h, env)))
    except RuntimeError as exc:
        print(f"one step at h = {h:g} s: breakdown failed: {exc}")
        return
    r0 = next(iter(rows.values()))
    sizes = (r0["n_in"], None, r0["n_real"], r0["n_bool"])
    print(f"one step at h = {h:g} s, call by call [us] (fmpy's FMU2Slave, all FMUs in one fresh process, "
          "best of 7 interleaved rounds of 300 steps; in brackets the slave's Python method alone):")
    print(f"  {'call':22s}" + "".join(f" {label:>24s}" for label in rows))

    def cell(r, k):
        return f"{r['fmpy'][k]:.1f}" + (f" [{r['python'][k]:.1f}]" if "python" in r else "")
    for k, call in enumerate(calls):
        name = call + (f" ({sizes[k]})" if sizes[k] else "")
        print(f"  {name:22s}" + "".join(f" {cell(r, k):>24s}" for r in rows.values()))
    sums = [f"{sum(r['fmpy']):.1f}" + (f" [{sum(r['python']):.1f}]" if "python" in r else "")
            for r in rows.values()]
    print(f"  {'the four calls':22s}" + "".join(f" {c:>24s}" for c in sums))
    print(f"  {'whole step (simulate)':22s}" + "".join(
        f" {per_step[label]:24.1f}" if label in per_step else f" {'-':>24s}" for label in rows))
    floor = None
    for label, r in rows.items():
        calls_us = sum(r["fmpy"])
        if r.get("in_shim"):
            over = f", {calls_us - floor:.1f} over the C floor's (the native step and the shim)" if floor else ""
            print(f"  {label}: the shim's fast path answers the four calls in C, no Python: "
                  f"{calls_us:.1f} us{over}")
            continue
        if "python" not in r:
            floor = calls_us
            if label in per_step:
                print(f"  {label}: fmpy's loop besides the four calls (input table, recording, "
                      f"bookkeeping) {per_step[label] - calls_us:.1f} us")
            continue
        wrapper = f"; pythonfmu's C++ <-> Python {calls_us - floor - sum(r['python']):.1f}" if floor else ""
        line = f"  {label}: slave's Python {sum(r['python']):.1f} us{wrapper}"
        if "native" in r:
            line += (f"; of the slave's do_step {r['python'][1]:.1f}, the native crane_advance "
                     f"{r['native'][0]:.1f} (Python around it {r['python'][1] - r['native'][0]:.1f})")
        print(line)
