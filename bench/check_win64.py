"""Does the win64 build of the native crane kernel compute what the Linux build does?

Usage::

    python bench/check_win64.py [--duration 10] [--tol 1e-12]

Cross-compiles the kernel with mingw-w64 (``truck_crane.native_build.build_native_win64``,
Debian package gcc-mingw-w64-x86-64) and ``bench/win64_harness.c`` into a Windows
program, and runs it under wine (Debian package wine64 or wine) on every shipped
scenario (``truck_crane.scenarios.ALL``, ``--duration`` simulated seconds each, the
commands sampled as ``run_scenario`` does). The harness loads the DLL with
LoadLibrary/GetProcAddress and calls, at the static start state, ``crane_rhs``,
``crane_evaluate`` (all diagnostics), ``crane_generators`` and ``crane_potential``,
then ``crane_advance`` every communication step (state and outputs). The same
calls on the Linux library (through ``truck_crane.native``) give the reference.

Each step starts from the state (and tipping latch) the Linux library started it
from, so a difference is what one call computes differently; ``crane_rhs`` is also
called at each step's start. Printed per scenario: how many numbers were compared,
how many are bit-identical, and the largest difference relative to the largest
|value| of the same quantity, or absolute where that is below 1 in SI units (a
quantity is an array of the evaluation at the start, or one state, derivative or
output over the run), for single evaluations (``crane_rhs``,
``crane_evaluate``, the kernels) and for whole steps (``crane_advance``: RK4
sub-steps, outputs). Exit status 1 if either exceeds ``--tol``, 2 if mingw-w64 or
wine is missing. Where a single evaluation differs by more than ``--tol``, the line
also gives the Linux library's own sensitivity of that quantity to one rounding (one
coordinate moved by one unit in the last place), for scale. The last column is the step measure with the Windows run stepping
on from its own states (a free run): where the C runtimes' sin, cos, pow or tanh
differ in a last bit, the dynamics carry that on, so this one grows with the
simulated time and is not held to ``--tol``.
What this does not test: a Windows Python host (ctypes on Windows, pythonfmu's Windows
binary); the harness is a C program.
"""
from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "fmu_src"))

from truck_crane import native, native_build                      # noqa: E402
from truck_crane.model import N_GEN as NGEN                        # noqa: E402
from truck_crane.scenarios import ALL                              # noqa: E402
from truck_crane.signals import INPUT_INDEX, OUTPUTS               # noqa: E402
from truck_crane.simulator import CraneSimulator                   # noqa: E402

NQ, NX, NU, NOUT = native._NQ, native._NX, native._NU, native._NOUT     # crane_step.h


def wine() -> str | None:
    for exe in ("wine64", "wine", "/usr/lib/wine/wine64"):
        if shutil.which(exe):
            return shutil.which(exe)
    return None


def schedule(scenario, sim, duration: float) -> tuple[float, np.ndarray]:
    """Inputs of each communication step, as run_scenario applies them."""
    h = scenario.output_interval
    n = int(round(duration / h))
    u = sim.inputs.copy()
    rows = np.empty((n, NU))
    for k in range(n):
        for name, prof in scenario.commands.items():
            u[INPUT_INDEX[name]] = prof(k * h) if callable(prof) else float(prof)
        rows[k] = u
    return h, rows


def linux_reference(st: native.NativeStepper, x0, h, sub, U):
    """The harness's sequence of calls on the Linux library, and the state and latch
    each step started from."""
    lib = native.load_native()
    xdot = st.rhs(x0, U[0])
    _, d = st.evaluate(x0, U[0], diagnostics=True)
    diag = np.concatenate([d["M"].ravel(), d["Q"], d["h"], d["drive"], d["r"].ravel(), d["vel"].ravel(),
                           d["support"], [d["V"], d["T"], d["rope"], d["lc"], d["dlc"]]])
    r, J, gam = lib.generators(x0[:NQ], x0[NQ:2 * NQ], st._p)
    V, dV = lib.potential(x0[:NQ], st._p)
    parts = [xdot, diag, np.concatenate([r.ravel(), J.ravel(), gam.ravel()]), np.concatenate([[V], dV])]
    st.x[:] = x0
    st.out[:] = 0.0
    tipped = False
    steps = np.empty((len(U), NX + 1 + NX + NOUT))
    starts, latches = np.empty((len(U), NX)), np.zeros(len(U), dtype="<i4")
    for k, u in enumerate(U):
        starts[k], latches[k] = st.x, tipped
        st.u[:] = u
        xdot = st.rhs(st.x, u)
        rc = st.advance(h, sub, tipped)
        if rc >= 0:
            tipped = bool(rc & native.ADVANCE_TIPPED)
        steps[k] = np.concatenate([xdot, [rc], st.x, st.out])
    return parts + [steps.ravel()], starts, latches


def harness_input(st: native.NativeStepper, x0, h, sub, U, starts, latches, free_run: bool) -> bytes:
    c = st._c
    raw = ctypes.string_at(ctypes.addressof(c), ctypes.sizeof(c))
    return b"".join([struct.pack("<i", len(raw)), raw, struct.pack("<i", st._p.size), st._p.tobytes(),
                     st._W.tobytes(), st._M_ch.tobytes(),
                     np.ascontiguousarray(st._C, dtype="<f8").tobytes(), np.asarray(x0, float).tobytes(),
                     struct.pack("<ddii", h, sub, len(U), int(free_run)), np.ascontiguousarray(U).tobytes(),
                     np.ascontiguousarray(starts).tobytes(), latches.tobytes()])


#: names of the quantities() in order, and whether each is one evaluation (else a step)
NAMES = (["x' (qd)", "x' (qdd)"] + [f"x'[{i}]" for i in range(2 * NQ, NX)]
         + ["M", "Q", "h", "drive", "r", "vel", "support", "V", "T", "rope", "lc", "dlc"]
         + ["generators r", "generators J", "generators gamma", "potential V", "potential dV"]
         + [f"x'[{i}]" for i in range(NX)]
         + ["advance result"] + [f"x[{i}]" for i in range(NX)] + [o.name for o in OUTPUTS])
ONE_EVALUATION = [i < NX - 2 * NQ + 2 + 12 + 5 + NX for i in range(len(NAMES))]


def quantities(parts: list[np.ndarray], n_steps: int) -> list[np.ndarray]:
    """The compared numbers grouped by quantity: each array of the evaluation at x0
    (x' split into qd, qdd and the four extra states), and each column of the steps
    (result code, x[i], output i) over time."""
    xdot, diag, gen, pot, steps = parts
    cut = lambda a, sizes: np.split(a, np.cumsum(sizes)[:-1])          # noqa: E731
    groups = cut(xdot, [NQ, NQ] + [1] * (NX - 2 * NQ))
    groups += cut(diag, [NQ * NQ, NQ, NQ, NQ, 3 * NGEN, 3 * NGEN, 4, 1, 1, 1, 1, 1])
    groups += cut(gen, [3 * NGEN, 3 * NGEN * NQ, 3 * NGEN]) + cut(pot, [1, NQ])
    return groups + list(steps.reshape(n_steps, -1).T)


def compare(ref: list[np.ndarray], got: np.ndarray, n_steps: int):
    """Numbers compared, bit-identical, and for one evaluation and for one step: the
    largest |difference| / largest |value| of its quantity and that quantity's name."""
    sizes = [a.size for a in ref]
    if got.size != sum(sizes):
        raise SystemExit(f"the harness wrote {got.size} numbers, expected {sum(sizes)}")
    n = same = 0
    worst = {True: (0.0, "-"), False: (0.0, "-")}
    pairs = zip(NAMES, ONE_EVALUATION, quantities(ref, n_steps),
                quantities(np.split(got, np.cumsum(sizes)[:-1]), n_steps))
    for name, evaluation, a, b in pairs:
        n += a.size
        same += int(np.count_nonzero((a == b) | (np.isnan(a) & np.isnan(b))))
        if not np.array_equal(np.isnan(a), np.isnan(b)):
            d = np.inf
        else:
            a, b = a[~np.isnan(a)], b[~np.isnan(b)]
            # relative to the quantity's largest |value|, absolute below 1 (SI units): a
            # quantity that stays near zero (a sway across a symmetric lift, a crane at
            # rest) is all rounding noise, which no relative measure can judge
            d = float(np.max(np.abs(a - b), initial=0.0)) / max(float(np.max(np.abs(a), initial=0.0)), 1.0)
        if d > worst[evaluation][0]:
            worst[evaluation] = (d, name)
    return n, same, worst[True], worst[False]


def one_ulp_sensitivity(st: native.NativeStepper, starts, U, column: str) -> float:
    """The Linux library's own sensitivity of x' component ``column`` (a name x'[i]) to
    one rounding: the largest change when one coordinate q_j of a step's start state
    moves by one unit in the last place, in the measure of compare() (every 10th step)."""
    i = int(column[3:-1])
    values = np.array([st.rhs(x, u)[i] for x, u in zip(starts, U)])
    scale = max(float(np.max(np.abs(values))), 1.0)
    worst = 0.0
    for x, u, v in zip(starts[::10], U[::10], values[::10]):
        for j in range(NQ):
            xj = x.copy()
            xj[j] = np.nextafter(xj[j], np.inf)
            worst = max(worst, abs(st.rhs(xj, u)[i] - v))
    return worst / scale


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per scenario (default 10)")
    ap.add_argument("--tol", type=float, default=1e-12, help="largest relative difference allowed")
    args = ap.parse_args(argv)
    mingw, wine_exe = shutil.which(native_build.MINGW_CC), wine()
    if not mingw or not wine_exe:
        print(f"cannot check: {native_build.MINGW_CC} {'found' if mingw else 'missing'}, "
              f"wine {'found' if wine_exe else 'missing'}")
        return 2
    linux_lib = native_build.library_path() or native_build.build_native()
    dll = native_build.build_native_win64()
    gcc_version = subprocess.run([mingw, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    wine_version = subprocess.run([wine_exe, "--version"], capture_output=True, text=True).stdout.strip()
    print(f"# Linux library: {linux_lib.name}\n# win64 library: {dll.name} ({gcc_version})\n# run under {wine_version}")
    failed = False
    with tempfile.TemporaryDirectory(prefix="crane_win64_") as tmp:
        tmp = Path(tmp)
        exe = tmp / "win64_harness.exe"
        src_dir = native_build.HEADERS[0].parent
        subprocess.run([mingw, "-O2", "-std=c99", "-I", str(src_dir), str(ROOT / "bench" / "win64_harness.c"),
                        "-o", str(exe)], check=True)
        env = {**os.environ, "WINEDEBUG": "-all", "WINEPREFIX": os.environ.get("WINEPREFIX", str(tmp / "prefix"))}
        print(f"{'':19s} {'':5s} {'':7s} {'':7s} {'one evaluation':^19s} {'one step':^21s} {'free run':>8s}")
        print(f"{'scenario':19s} {'steps':>5s} {'numbers':>7s} {'same':>7s} {'max diff':>8s} {'in':>10s} "
              f"{'max diff':>8s} {'in':>12s} {'max diff':>8s}")
        for name, make in ALL.items():
            scenario = make()
            sim = CraneSimulator(scenario.parameters, backend="native")
            sim.initialize(0.0)
            h, U = schedule(scenario, sim, min(args.duration, scenario.duration))
            st = native.NativeStepper(sim.model)
            x0 = sim.x.copy()
            ref, starts, latches = linux_reference(st, x0, h, sim.sub_step, U)
            results = []
            for free_run in (False, True):
                (tmp / "in.bin").write_bytes(harness_input(st, x0, h, sim.sub_step, U, starts, latches, free_run))
                res = subprocess.run([wine_exe, str(exe), str(dll), str(tmp / "in.bin"), str(tmp / "out.bin")],
                                     capture_output=True, text=True, env=env, timeout=600)
                if res.returncode != 0:
                    raise SystemExit(f"{name}: harness failed ({res.returncode}): {res.stderr.strip()[-400:]}")
                results.append(compare(ref, np.fromfile(tmp / "out.bin", dtype="<f8"), len(U)))
            (n, same, (e, e_in), (s, s_in)), (_, _, _, (drift, _)) = results
            ulp = one_ulp_sensitivity(st, starts, U, e_in) if e > args.tol and e_in.startswith("x'[") else None
            failed |= not max(e, s) <= args.tol
            print(f"{name:19s} {len(U):5d} {n:7d} {same:7d} {e:8.2g} {e_in:>10s} {s:8.2g} {s_in:>12s} {drift:8.2g}"
                  + (f"   (Linux, one ulp of one q: {ulp:.2g} in {e_in})" if ulp is not None else ""))
    print("FAILED: differences above" if failed else f"OK: every number within {args.tol:g}",
          f"--tol {args.tol:g}" if failed else "")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
