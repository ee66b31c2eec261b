"""Derive all kernels and write ``truck_crane/generated/crane_eom.{py,c}``.

Run ``python -m truck_crane.derivation`` after changing the kinematics or energies;
``tests/test_derivation.py`` checks that regeneration reproduces the committed files.
"""
from __future__ import annotations

import time
from pathlib import Path

import sympy as sp

from . import energies, framewise
from .codegen import Kernel, emit_c, emit_python
from .kinematics import P_NAMES, cylinder_length, p, q, qd

GENERATED_DIR = Path(__file__).resolve().parent.parent / "generated"
#: kernels of every right-hand-side evaluation (multiversioned in the C: codegen.C_CLONES)
RHS_KERNELS = ("generators", "potential", "dissipation", "cylinder")
HEADER = "Equations of motion of the 18-coordinate truck crane (Mijailovic), derived with sympy."


def flat(m: sp.Matrix) -> list:
    return [m[i, j] for i in range(m.rows) for j in range(m.cols)]


def build_kernels() -> list[Kernel]:
    frame, gt = framewise.generator_program()
    n = len(gt)
    r = [e for _, ri, _, _ in gt for e in ri]
    J = [e for _, _, Ji, _ in gt for e in flat(Ji)]
    gam = [e for _, _, _, gi in gt for e in gi]
    kin = Kernel("generators", [("q", q), ("qd", qd), ("p", p)],
                 [("r", (n, 3), r), ("J", (n, 3, 18), J), ("gam", (n, 3), gam)],
                 doc="Generator positions r (n,3), Jacobians J (n,3,18), gamma = dJ/dt qd (n,3).",
                 intermediates=frame)
    V = energies.potential_energy()
    pot = Kernel("potential", [("q", q), ("p", p)],
                 [("V", (1,), [V]), ("dV", (18,), [sp.diff(V, x) for x in q])],
                 doc="Smooth potential energy V and its gradient dV/dq.")
    Phi = energies.dissipation_function()
    dis = Kernel("dissipation", [("q", q), ("qd", qd), ("p", p)],
                 [("Phi", (1,), [Phi]), ("dPhi", (18,), [sp.diff(Phi, x) for x in qd])],
                 doc="Rayleigh dissipation function Phi and dPhi/dqd.")
    lc = cylinder_length()
    cyl = Kernel("cylinder", [("q", q), ("p", p)],
                 [("lc", (1,), [lc]), ("dlc", (1,), [sp.diff(lc, q[12])]),
                  ("ddlc", (1,), [sp.diff(lc, q[12], 2)])],
                 doc="Luffing cylinder length, d/dq12 and d2/dq12^2.")
    ch = energies.chassis_terms()
    chk = Kernel("chassis", [("q", q), ("p", p)],
                 [("m", (len(ch),), [m for m, _, _ in ch]),
                  ("r", (len(ch), 3), [e for _, ri, _ in ch for e in ri]),
                  ("J", (len(ch), 3, 18), [e for _, _, Ji in ch for e in flat(Ji)])],
                 doc="Chassis point masses m, positions r and constant Jacobians J.")
    pm = Kernel("point_masses", [("p", p)],
                [("m", (len(energies.point_masses()),), energies.point_masses())],
                doc="Masses of the point generators (boom points, tip, load).")
    return [kin, pot, dis, cyl, chk, pm]


def generate() -> tuple[str, str]:
    kernels = build_kernels()
    return emit_python(kernels, HEADER, {"P_NAMES": P_NAMES, "N_GEN": len(kernels[0].outputs[0][2]) // 3}), emit_c(kernels, HEADER, RHS_KERNELS)


def main() -> None:
    t0 = time.perf_counter()
    py, c = generate()
    GENERATED_DIR.mkdir(exist_ok=True)
    (GENERATED_DIR / "crane_eom.py").write_text(py)
    (GENERATED_DIR / "crane_eom.c").write_text(c)
    print(f"derived and generated in {time.perf_counter() - t0:.1f} s -> {GENERATED_DIR}")


if __name__ == "__main__":
    main()
