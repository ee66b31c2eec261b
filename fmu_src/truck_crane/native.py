"""Native (C) backend: the generated kernels and the whole communication step compiled.

Two layers, both in one shared library built from C sources shipped in the package:

1. ``generated/crane_eom.c`` - the same CSE program as ``generated/crane_eom.py``
   printed as C. :func:`load_native` wraps its six functions with ``ctypes`` so that
   they have the signatures of the Python kernels (``truck_crane.kernels``).
2. ``native_src/crane_step.c``, ``crane_mass.c``, ``crane_outputs.c`` - hand-written
   C mirror of ``CraneModel.evaluate`` and ``CraneSimulator.step`` (RK4 sub-stepping,
   outputs), so that one communication step is one native call.
   :class:`NativeStepper` fills the model constants once from a
   :class:`~truck_crane.model.CraneModel` and exposes ``rhs(x, u)`` and
   ``step(x, u, h)``.

Which C function mirrors which Python function (keep them in step when model.py,
forces.py or simulator.py change; ``tests/test_native_step.py`` compares them)::

    crane_step.c                Python
    ------------------------    ----------------------------------------------------
    unilateral_spring()         forces.unilateral_spring
    coulomb()                   forces.coulomb
    rope_stiffness()            forces.rope_stiffness
    follower()                  forces.follower
    model_lead()                CraneModel.lead
    model_rope()                CraneModel.rope
    drive_command()             CraneModel._command
    evaluate_rope()             CraneModel._evaluate (slack: the rigid rope's q13 free)
    rope_stage()                CraneModel.rope_stage (the rigid rope taut or slack)
    rigid_rope_after()          CraneSimulator._rigid_rope_after (re-tightening impact)
    crane_evaluate()            CraneModel.evaluate (crane_rhs: without diagnostics;
                                struct crane_diag: the diagnostics dict), section by
                                section in the same order: generators and mass matrix,
                                smooth forces, supports, rope, lead line, load-ground
                                contact, wind, friction, drive inputs, kinematic
                                followers and winch follower, partition solve,
                                drive power, state derivative
    solve_cholesky()            numpy.linalg.solve (M_ff is symmetric positive definite)
    crane_step()                CraneSimulator.step: sub-step count, RK4 loop,
                                finiteness check (the input check and the outputs
                                stay in Python)

    crane_mass.c                Python
    ------------------------    ----------------------------------------------------
    crane_mass_matrix()         the mass matrix and h of CraneModel.evaluate (the
                                generic sum over generators there, rigid-body form
                                through the upper frame here)

    crane_outputs.c             Python
    ------------------------    ----------------------------------------------------
    crane_outputs()             CraneSimulator._compute_outputs (signals.OUTPUTS)
    crane_advance()             CraneSimulator.step on the native path: input check,
                                crane_step, finiteness and max-lift checks, tipping
                                latch, outputs at the new state (the messages of
                                SimulationError stay in Python)

    crane_checks.c              Python
    ------------------------    ----------------------------------------------------
    crane_check_step()          the checks of crane_fmi.slave_base.TableSlave.do_step
                                (step size, time) and of CraneSimulator.step (inputs)

    struct crane_model          truck_crane.layout.CRANE_MODEL: each field, its C type
    (crane_layout.h)            and how layout.fill_model gets it from a CraneModel;
                                the ctypes twins here are built from the same entries

Building and locating the library (file name with a source hash, build on first use,
compile flags): :mod:`truck_crane.native_build`.
"""
from __future__ import annotations

import ctypes
import sys
import threading
import types

import numpy as np

from . import layout, native_build
from .loggers import LazyLogger
from .native_build import build_native, library_path   # noqa: F401  (public API)

log = LazyLogger(__name__)     # logging: imported at the first message

__all__ = ["build_native", "load_native", "library_path", "check_step", "NativeStepper", "NativeLibraryError"]

KERNEL_NAMES = ("generators", "potential", "dissipation", "cylinder", "chassis", "point_masses")

# The loaded libraries, by source hash, kept on ``sys``: every FMU extraction imports this
# module afresh from its own folder, and a cache of the module would load the same
# library again from each (bench/bench_memory.py: 718 -> 550 kB per simulate_fmu call).
_lock = sys.__dict__.setdefault("_truck_crane_native_lock", threading.Lock())
_cache: dict[str, types.SimpleNamespace] = sys.__dict__.setdefault("_truck_crane_native_libraries", {})


class NativeLibraryError(OSError):
    """A library is there under this platform's and these sources' name, but it is not
    usable (e.g. it lacks the kernels' symbols): backend "auto" falls back to the
    Python kernels, and the FMU says so in its log (unlike a platform without one)."""

    unusable_library = True


def _ptr(a: np.ndarray) -> int:
    # through the buffer protocol: 0.6 us, against 1.7 us for __array_interface__ (a
    # dict built per call; an FMU's initialization takes some 900 pointers)
    try:
        return ctypes.addressof(ctypes.c_char.from_buffer(a))
    except (TypeError, ValueError):     # read-only, empty or not contiguous
        return a.__array_interface__["data"][0]


def _as_input(a, n: int) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if not a.flags.c_contiguous:
        a = np.ascontiguousarray(a)
    if a.size != n:
        raise ValueError(f"expected {n} values, got shape {a.shape}")
    return a


def load_native() -> types.SimpleNamespace:
    """Namespace of the compiled kernels with the Python kernels' signatures.

    ``generators(q, qd, p) -> (r (n,3), J (n,3,18), gam (n,3))``,
    ``potential(q, p) -> (V, dV)``, ``dissipation(q, qd, p) -> (Phi, dPhi)``,
    ``cylinder(q, p) -> (lc, dlc, ddlc)``, ``chassis(q, p) -> (m, r, J)``,
    ``point_masses(p) -> m`` and ``P_NAMES``. Every call returns fresh arrays
    (callers keep references, e.g. in the model's diagnostics); scalars as float.

    Raises
    ------
    OSError
        The library is missing and cannot be built, or it does not load.
    """
    key = native_build.source_hash()
    with _lock:
        if key in _cache:
            return _cache[key]
        lib = native_build.load_library()
        # a library of other sources, or a damaged one, under this hash's name: an
        # OSError like a missing library, so that backend "auto" falls back to Python
        # (ctypes raises AttributeError at the first lookup of an absent symbol)
        absent = [f"crane_{name}" for name in KERNEL_NAMES if not hasattr(lib, f"crane_{name}")]
        if absent:
            raise NativeLibraryError(f"{lib._name} lacks the symbols {', '.join(absent)}: not the "
                                     "crane kernel of these sources")
        p_names, kernel_sizes = native_build.kernel_layout()
        missing = set(KERNEL_NAMES) - set(kernel_sizes)
        if missing:
            raise OSError(f"generated C source lacks kernels {sorted(missing)}")
        n_p = len(p_names)
        ns = types.SimpleNamespace(name="native", P_NAMES=p_names, library=lib, layout=kernel_sizes)
        n_gen = kernel_sizes["generators"][0][1] // 3
        n_ch = kernel_sizes["chassis"][0][1]
        ns.N_GEN, ns.N_CHASSIS = n_gen, n_ch
        vp = ctypes.c_void_p
        for name in KERNEL_NAMES:
            f = getattr(lib, f"crane_{name}")
            f.restype = None
        g = lib.crane_generators
        g.argtypes = [vp] * 6

        def generators(q, qd, p):
            q, qd, p = _as_input(q, 18), _as_input(qd, 18), _as_input(p, n_p)
            r, J, gam = np.empty((n_gen, 3)), np.empty((n_gen, 3, 18)), np.empty((n_gen, 3))
            g(_ptr(q), _ptr(qd), _ptr(p), _ptr(r), _ptr(J), _ptr(gam))
            return r, J, gam

        pot = lib.crane_potential
        pot.argtypes = [vp] * 4

        def potential(q, p):
            q, p = _as_input(q, 18), _as_input(p, n_p)
            out = np.empty(19)
            pot(_ptr(q), _ptr(p), _ptr(out), _ptr(out) + 8)
            return float(out[0]), out[1:]

        dis = lib.crane_dissipation
        dis.argtypes = [vp] * 5

        def dissipation(q, qd, p):
            q, qd, p = _as_input(q, 18), _as_input(qd, 18), _as_input(p, n_p)
            out = np.empty(19)
            dis(_ptr(q), _ptr(qd), _ptr(p), _ptr(out), _ptr(out) + 8)
            return float(out[0]), out[1:]

        cyl = lib.crane_cylinder
        cyl.argtypes = [vp] * 5

        def cylinder(q, p):
            q, p = _as_input(q, 18), _as_input(p, n_p)
            out = np.empty(3)
            a = _ptr(out)
            cyl(_ptr(q), _ptr(p), a, a + 8, a + 16)
            return float(out[0]), float(out[1]), float(out[2])

        ch = lib.crane_chassis
        ch.argtypes = [vp] * 5

        def chassis(q, p):
            q, p = _as_input(q, 18), _as_input(p, n_p)
            m, r, J = np.empty(n_ch), np.empty((n_ch, 3)), np.empty((n_ch, 3, 18))
            ch(_ptr(q), _ptr(p), _ptr(m), _ptr(r), _ptr(J))
            return m, r, J

        n_pm = kernel_sizes["point_masses"][0][1]
        pm = lib.crane_point_masses
        pm.argtypes = [vp] * 2

        def point_masses(p):
            p = _as_input(p, n_p)
            m = np.empty(n_pm)
            pm(_ptr(p), _ptr(m))
            return m

        ns.generators, ns.potential, ns.dissipation = generators, potential, dissipation
        ns.cylinder, ns.chassis, ns.point_masses = cylinder, chassis, point_masses
        _check_kernel_sizes(kernel_sizes)
        _cache[key] = ns
        return ns


def _check_kernel_sizes(kernel_sizes) -> None:
    expect = {"potential": [1, 18], "dissipation": [1, 18], "cylinder": [1, 1, 1]}
    for name, sizes in expect.items():
        got = [s for _, s in kernel_sizes[name]]
        if got != sizes:
            raise OSError(f"generated kernel {name} has output sizes {got}, expected {sizes}")
    n_gen = kernel_sizes["generators"][0][1] // 3
    if [s for _, s in kernel_sizes["generators"]] != [3 * n_gen, 54 * n_gen, 3 * n_gen]:
        raise OSError(f"generated kernel generators has unexpected sizes {kernel_sizes['generators']}")


# ---- the whole communication step in C ----------------------------------------------
_CONSTANTS = {name: value for name, value, _ in layout.CONSTANTS}
_NQ, _NX, _NU, _NOUT = (_CONSTANTS[k] for k in ("CRANE_NQ", "CRANE_NX", "CRANE_NU", "CRANE_NOUT"))
#: crane_advance result codes (layout.ADVANCE_CODES): < 0 failed step, >= 0 success flags
_ADVANCE = {name: value for name, value, _ in layout.ADVANCE_CODES}
ADVANCE_BAD_INPUT, ADVANCE_NON_FINITE, ADVANCE_LIFT, ADVANCE_BAD_STEP = (
    _ADVANCE[k] for k in ("BAD_INPUT", "NON_FINITE", "LIFT", "BAD_STEP"))
ADVANCE_TIPPED, ADVANCE_OUTPUTS_NAN = _ADVANCE["TIPPED"], _ADVANCE["OUTPUTS_NAN"]
#: crane_check_step result codes (layout.CHECK_CODES)
CHECK = types.SimpleNamespace(**{name: value for name, value, _ in layout.CHECK_CODES})

# ctypes twins of the structs, built from the same description as crane_layout.h
_CraneModel = layout.structure("crane_model")
_CraneDiag = layout.structure("crane_diag")
_AdvanceInfo = layout.structure("crane_advance_info")


# generator layout assemble_mass_frame() (crane_step.c) is written for
_FRAME_COLS = (0, 1, 2, 3, 4, 5, 6, 11, 14, 16, 17)     # move the upper frame (o, R)
_BOOM_COLS = (7, 8, 12, 15)                              # move boom points within it


def _check_frame_layout(model) -> None:
    """OSError unless generators and W have the layout the C mass assembly assumes:
    0 origin, 1..3 axes, 4..13 boom points and tip moving only with the frame and boom
    coordinates, 14 the load; W the rigid upper block plus point masses."""
    from . import model as M
    if (M.N_GEN, M.G_ORIGIN, M.G_TIP, M.G_LOAD) != (15, 0, 13, 14):
        raise OSError("the native mass assembly was written for another generator layout")
    W = np.asarray(model.W)
    if np.any(W[:4, 4:]) or np.any(W[4:, 4:] - np.diag(np.diag(W[4:, 4:]))):
        raise OSError("the native mass assembly expects W = rigid upper block + point masses")
    # a generic state (no zero, no symmetry); not numpy.random: 8 ms of imports at start-up
    k = np.arange(M.N_Q)
    q = 0.1 * np.sin(1.0 + 2.3 * k)
    q[12], q[13], q[15] = 0.8, 5.0, max(float(model.par["boom.length_start"]), 1.0)
    _, J, _ = model.eom.generators(q, np.cos(0.7 + 1.9 * k), model.p)
    other = [c for c in range(M.N_Q) if c not in _FRAME_COLS]
    loose = [c for c in other if c not in _BOOM_COLS]
    if np.any(J[:4][:, :, other]) or np.any(J[4:14][:, :, loose]):
        raise OSError("the native mass assembly expects the upper frame and boom coordinates "
                      f"{_FRAME_COLS} / {_BOOM_COLS}")


def check_step(t: float, t_last: float, h: float, u=(), lower=None, upper=None) -> tuple[int, int]:
    """``crane_check_step`` of the library: (a :data:`CHECK` code, the index of the
    failing input or -1) for a step from t to t + h after one that ended at t_last."""
    lib = load_native().library
    f = lib.crane_check_step
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_double] * 3 + [ctypes.c_int] + [ctypes.c_void_p] * 4
    u = np.ascontiguousarray(u, dtype=np.float64)
    bounds = [None if b is None else np.ascontiguousarray(b, dtype=np.float64) for b in (lower, upper)]
    for b in bounds:
        if b is not None and b.size != u.size:
            raise ValueError(f"bounds of {b.size} values for {u.size} inputs")
    bad = ctypes.c_int(-2)
    code = f(float(t), float(t_last), float(h), u.size, u.ctypes.data if u.size else None,
             *[None if b is None else b.ctypes.data for b in bounds], ctypes.byref(bad))
    return code, bad.value


class NativeStepper:
    """One communication step of a :class:`~truck_crane.model.CraneModel` in one C call.

    The model's constants are copied once into the C ``struct crane_model``; build a
    new stepper after changing the model. ``step`` mirrors the RK4 loop of
    ``CraneSimulator.step`` (inputs held, equal sub-steps <= ``solver.max_step``) and
    ``rhs`` mirrors ``CraneModel.evaluate`` without diagnostics. A singular mass
    matrix gives NaN (the simulator's finiteness check then reports it). One stepper
    serves one thread at a time: its calls share argument buffers.

    Parameters
    ----------
    model : CraneModel
        Any backend; the stepper always runs the compiled code.
    """

    def __init__(self, model):
        from . import model as M
        lib = load_native().library
        lib.crane_model_size.restype = ctypes.c_int
        lib.crane_model_ngen.restype = ctypes.c_int
        lib.crane_diag_size.restype = ctypes.c_int
        lib.crane_step_abi.restype = ctypes.c_int
        lib.crane_advance_info_size.restype = ctypes.c_int
        if lib.crane_step_abi() != layout.ABI_TAG:
            raise OSError(f"the library's native step has ABI tag {lib.crane_step_abi():#x}, this "
                          f"package's layout {layout.ABI_TAG:#x} (rebuild it from these sources)")
        for name, twin in (("crane_model", _CraneModel), ("crane_diag", _CraneDiag),
                           ("crane_advance_info", _AdvanceInfo)):
            if getattr(lib, f"{name}_size")() != ctypes.sizeof(twin):
                raise OSError(f"struct {name} in the library does not match its ctypes twin")
        if lib.crane_model_ngen() != M.N_GEN:
            raise OSError("the native step was written for other model dimensions")
        _check_frame_layout(model)
        c = _CraneModel()
        # the arrays c points to (p, W, M_chassis: copies; C_modal: the model's own,
        # which the simulator's initialization fills in place): kept alive here
        self._arrays = layout.fill_model(model, c)
        self._c = c
        self._cp = ctypes.addressof(c)
        vp = ctypes.c_void_p
        self._rhs = lib.crane_rhs
        self._rhs.argtypes, self._rhs.restype = [vp, vp, vp, vp], ctypes.c_int
        self._eval = lib.crane_evaluate
        self._eval.argtypes, self._eval.restype = [vp, vp, vp, vp, vp], ctypes.c_int
        self._diag = _CraneDiag()
        d = self._diag                   # numpy views of its arrays, made once

        def view(field, *shape):
            f = getattr(_CraneDiag, field)
            return np.frombuffer(d, np.float64, f.size // 8, f.offset).reshape(shape or (-1,))
        self._diag_arrays = dict(M=view("M", _NQ, _NQ), support=view("support"), r=view("r", -1, 3),
                                 vel=view("vel", -1, 3), drive=view("drive"), Q=view("Q"), h=view("h"))
        self._p_diag = ctypes.addressof(d)
        self._x_arg, self._u_arg, self._xdot = np.zeros(_NX), np.zeros(_NU), np.zeros(_NX)
        self._p_x_arg, self._p_u_arg, self._p_xdot = _ptr(self._x_arg), _ptr(self._u_arg), _ptr(self._xdot)
        self._step = lib.crane_step
        self._step.argtypes = [vp, vp, vp, ctypes.c_double, ctypes.c_double, vp]
        self._step.restype = ctypes.c_int
        self.max_step = c.max_step
        # the simulator's step on the stepper's own buffers: pointers computed once
        self.x = np.zeros(_NX)          # state, overwritten by a successful advance()
        self.u = np.zeros(_NU)          # inputs
        self.out = np.zeros(_NOUT)      # outputs of the last advance() / fill_outputs()
        self.info = _AdvanceInfo()      # details of the last advance() (error reports)
        self._bufs = (self._cp, _ptr(self.x), _ptr(self.u))
        self._p_out, self._p_info = _ptr(self.out), ctypes.addressof(self.info)
        self._advance = lib.crane_advance
        self._advance.argtypes = [vp, vp, vp, ctypes.c_double, ctypes.c_double, ctypes.c_int, vp, vp]
        self._advance.restype = ctypes.c_int
        self._outputs = lib.crane_outputs
        self._outputs.argtypes = [vp, vp, vp, ctypes.c_int, vp]
        self._outputs.restype = ctypes.c_int
        self._check = lib.crane_check_step

    @classmethod
    def for_model(cls, model):
        """A stepper if ``model`` runs on the native kernels, else None (also, with a
        logged notice, if the library's step does not match this module)."""
        if getattr(model.eom, "name", None) != "native":
            return None
        try:
            return cls(model)
        except (OSError, AttributeError) as exc:
            log.info("native crane step not available (%s); stepping in Python", exc)
            return None

    def set_q8_unloaded(self, value: float) -> None:
        """The paper's zero of q8 (known after the statics), for boom.dip_vertical_paper."""
        self._c.q8_unloaded = float(value)

    def _load(self, x, u) -> None:
        """x, u into the stepper's argument buffers (their addresses computed once: the
        statics and the linearization call rhs/evaluate some 200 times at start-up)."""
        self._x_arg[:] = _as_input(x, _NX).reshape(_NX)
        self._u_arg[:] = _as_input(u, _NU).reshape(_NU)

    def rhs(self, x, u) -> np.ndarray:
        """State derivative x' = f(x, u), as ``CraneModel.evaluate(x, u)``."""
        self._load(x, u)
        self._rhs(self._cp, self._p_x_arg, self._p_u_arg, self._p_xdot)
        return self._xdot.copy()

    def evaluate(self, x, u, diagnostics: bool = False):
        """``CraneModel.evaluate`` in C: x' and, if asked, the same diagnostics dict
        (M, V, T, support, rope, r, vel, lc, dlc, drive, on_ground, at_stop, Q, h)."""
        if not diagnostics:
            return self.rhs(x, u)
        self._load(x, u)
        d = self._diag
        self._eval(self._cp, self._p_x_arg, self._p_u_arg, self._p_xdot, self._p_diag)
        out = {k: v.copy() for k, v in self._diag_arrays.items()}
        out.update(V=d.V, T=d.T, rope=d.rope, lc=d.lc, dlc=d.dlc, on_ground=bool(d.on_ground),
                   at_stop=bool(d.at_stop))
        return self._xdot.copy(), out

    def step(self, x, u, h: float, sub_step: float | None = None) -> np.ndarray:
        """State after the communication interval h with inputs u held (new array).

        RK4 on ``max(1, ceil(h / sub_step - 1e-9))`` equal sub-steps, as
        ``CraneSimulator.step``; ``sub_step`` defaults to ``solver.max_step`` (pass
        the simulator's stability-bounded ``sub_step``).
        """
        x, u = _as_input(x, _NX), _as_input(u, _NU)
        x_new = np.empty(_NX)
        self._step(self._cp, _ptr(x), _ptr(u), float(h), float(sub_step or 0.0), _ptr(x_new))
        return x_new

    # ---- on the stepper's buffers x, u, out (the simulator's hot path) ----------------
    def advance(self, h: float, sub_step: float, tipped: bool) -> int:
        """``CraneSimulator.step`` on ``self.x`` and ``self.u`` in one C call.

        Checks the inputs, integrates (as :meth:`step`), checks finiteness and
        ``stability.max_lift``; on success overwrites ``self.x``, applies the tipping
        latch and writes the outputs at the new state into ``self.out``. Returns an
        ``ADVANCE_*`` code: < 0 a failed step (``self.x``, ``self.out`` untouched,
        details in ``self.info``), else the flags ``ADVANCE_TIPPED`` (latch set) and
        ``ADVANCE_OUTPUTS_NAN``.
        """
        cp, px, pu = self._bufs
        return self._advance(cp, px, pu, h, sub_step, tipped, self._p_out, self._p_info)

    def c_binding(self) -> dict:
        """Addresses for C code that calls ``crane_advance`` on this stepper's buffers
        itself, as :meth:`advance` does (valid while the stepper lives): ``model``,
        ``x``, ``u``, ``out``, ``info`` (and ``info_size``), ``advance`` (the function)
        and ``check`` (``crane_check_step``, the step's checks before it)."""
        return dict(model=self._cp, x=_ptr(self.x), u=_ptr(self.u), out=self._p_out, info=self._p_info,
                    info_size=ctypes.sizeof(self.info),
                    advance=ctypes.cast(self._advance, ctypes.c_void_p).value,
                    check=ctypes.cast(self._check, ctypes.c_void_p).value)

    def fill_outputs(self, tipped: bool) -> bool:
        """Outputs at ``self.x``, ``self.u`` into ``self.out``; True if all are finite."""
        cp, px, pu = self._bufs
        return self._outputs(cp, px, pu, tipped, self._p_out) == 1

    def outputs(self, x, u, tipped: bool = False) -> np.ndarray:
        """``CraneSimulator._compute_outputs`` at (x, u) in C, as a new array."""
        x, u = _as_input(x, _NX), _as_input(u, _NU)
        o = np.empty(_NOUT)
        self._outputs(self._cp, _ptr(x), _ptr(u), int(tipped), _ptr(o))
        return o
