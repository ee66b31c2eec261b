"""Cost of the crane's right-hand side and real-time factor of the simulator.

Usage::

    python bench/bench_kernel.py [--case 1] [--duration 2.0] [--repeat 300]

Prints microseconds per RHS evaluation for
  * python:         CraneModel.evaluate on the pure-Python generated kernels,
  * python+native:  CraneModel.evaluate (numpy) on the compiled kernels,
  * native:         NativeStepper.rhs, the whole evaluate in C, one ctypes call each,
  * native, in C:   the same evaluation inside one C call (NativeStepper.step over 1 s
                    in RK4 sub-steps of 0.1 ms: 40,000 evaluations), without the
                    ctypes call's own cost,
and the real-time factor RTF = simulated time / wall-clock time (> 1 is faster than
real time) of a Table 1 hoisting run (hoist 0.25 m/s from t = 0.5 s) for 10 ms and 1 ms
communication steps, each step including the simulator's output vector:
  * python:         CraneSimulator(backend="python"),
  * python+native:  CraneSimulator(backend="native") with the RK4 loop in Python,
  * native step:    CraneSimulator as shipped: the RK4 loop in one C call per step
                    (NativeStepper.step), the outputs' diagnostics in C.
The header names the clone of the multiversioned right-hand side the CPU gets (AVX2 or
the x86-64 baseline; both compute the same bits). No assertions: figures depend on the
machine.
"""
from __future__ import annotations

import argparse
import platform
import time


from truck_crane.native import NativeStepper, library_path
from truck_crane.simulator import CraneSimulator
from truck_crane.statics import initial_state


def per_call_us(f, repeat: int) -> float:
    f()
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(repeat):
            f()
        best = min(best, (time.perf_counter() - t0) / repeat)
    return best * 1e6


def python_stepping(parameters):
    """CraneSimulator on the compiled kernels with its RK4 loop in Python."""
    sim = CraneSimulator(parameters, backend="native")
    sim._stepper = None
    return sim


def rhs_clone() -> str:
    """Which clone of the multiversioned right-hand side (native_src/crane_step.h,
    CRANE_CLONES) the loader picks here: GCC's resolver takes AVX2 where the CPU has it."""
    if platform.system() != "Linux" or platform.machine() != "x86_64":
        return "baseline (no multiversioning on this platform)"
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((ln.split(":", 1)[1].split() for ln in f if ln.startswith("flags")), [])
    except OSError:
        return "unknown"
    return "avx2 (the CPU has AVX2)" if "avx2" in flags else "baseline x86-64 (no AVX2)"


def scenario(case: int) -> dict:
    return {"load.lift_case": case, "load.mass": 3000.0, "slew.angle_start": 0.0}


def rtf(make, case: int, h: float, duration: float) -> float:
    sim = make(scenario(case))
    sim.initialize()
    n = round(duration / h)
    t0 = time.perf_counter()
    for k in range(n):
        sim.set_input("hoist.speed_cmd", 0.25 if k * h >= 0.5 - 1e-12 else 0.0)
        sim.step(h)
        sim.outputs()
    return n * h / (time.perf_counter() - t0)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", type=int, default=1, help="Table 1 lift case (1, 2, 3)")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds per RTF run")
    ap.add_argument("--repeat", type=int, default=300, help="calls per RHS timing")
    args = ap.parse_args(argv)

    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"library {library_path().name if library_path() else 'none'}")
    print(f"# right-hand side clone: {rhs_clone()}")
    sims = {b: CraneSimulator(scenario(args.case), backend=b) for b in ("python", "native")}
    x, u = initial_state(sims["python"].model)
    u[5] = 0.25
    stepper = NativeStepper(sims["native"].model)
    print("RHS evaluation [us per call]")
    rows = [("python", lambda: sims["python"].model.evaluate(x, u)),
            ("python+native", lambda: sims["native"].model.evaluate(x, u)),
            ("native", lambda: stepper.rhs(x, u))]
    for name, f in rows:
        reps = max(10, args.repeat // 10) if name == "python" else args.repeat
        print(f"  {name:<14s} {per_call_us(f, reps):10.1f}")
    in_c = per_call_us(lambda: stepper.step(x, u, 1.0, 1e-4), 1) / 40000
    print(f"  {'native, in C':<14s} {in_c:10.2f}")
    print(f"real-time factor, Table 1 case {args.case}, {args.duration:g} s simulated "
          "(simulated time / wall time)")
    print(f"  {'path':<14s} {'h = 10 ms':>10s} {'h = 1 ms':>10s}")
    paths = [("python", lambda p: CraneSimulator(p, backend="python")),
             ("python+native", python_stepping),
             ("native step", lambda p: CraneSimulator(p, backend="native"))]
    for name, make in paths:
        dur = min(args.duration, 1.0) if name == "python" else args.duration
        r = [rtf(make, args.case, h, dur) for h in (0.01, 0.001)]
        print(f"  {name:<14s} {r[0]:10.2f} {r[1]:10.2f}")


if __name__ == "__main__":
    main()
