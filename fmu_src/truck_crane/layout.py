"""The native kernel's data layout, written once: structs, constants, result codes.

One description of what Python and the C kernel (``native_src``) share:

* :data:`CRANE_MODEL`, :data:`CRANE_DIAG`, :data:`CRANE_ADVANCE_INFO` - the fields of
  ``struct crane_model``, ``crane_diag`` and ``crane_advance_info`` in order, each a
  :class:`Field` (name, C type, array length); a crane_model field also says how its
  value comes from a :class:`~truck_crane.model.CraneModel` (``fill``). A plain string
  in the tuple is a comment heading the fields after it.
* :data:`CONSTANTS` (dimensions and state indices), :data:`MODES` (drive modes),
  :data:`ADVANCE_CODES` and :data:`CHECK_CODES` (the results of ``crane_advance`` and
  ``crane_check_step``), :data:`STEP_TIME_TOLERANCE`.
* :data:`ABI_TAG` - a CRC of all of it and of the signal names (``signals``): the
  library reports the tag it was compiled with (``crane_step_abi()``), and
  :mod:`truck_crane.native` loads no library whose tag differs.

From it ``python -m truck_crane.derivation.layout_headers`` writes
``native_src/crane_layout.h`` and ``native_src/crane_output_index.h``
(``tests/test_regeneration.py`` fails when they are stale); at import this module
builds the ctypes twins of the structs (:func:`structure`), and :func:`fill_model`
fills a ``crane_model`` from a CraneModel. A new model constant for the C kernel is
one :class:`Field` here. Bump :data:`REVISION` when a C function's signature or
meaning changes (the tag then changes too).
"""
from __future__ import annotations

import ctypes
import math
import zlib
from typing import Any, Callable, NamedTuple

import numpy as np

from . import forces as F
from . import model as M
from .signals import INPUTS, OUTPUTS

__all__ = ["Field", "CONSTANTS", "CRANE_MODEL", "CRANE_DIAG", "CRANE_ADVANCE_INFO", "STRUCTS",
           "MODES", "ADVANCE_CODES", "CHECK_CODES", "STEP_TIME_TOLERANCE", "REVISION", "ABI_TAG",
           "abi_text", "abi_tag", "fields", "length", "structure", "fill_model"]

#: of the C functions' signatures and meanings (crane_step.h); part of the ABI tag
REVISION = 12

#: a step must start where the last one ended: |t - t_last| <= this * max(1, |t_last|)
#: (crane_check_step, the FMU slaves: crane_fmi.slave_base)
STEP_TIME_TOLERANCE = 1e-9


class Field(NamedTuple):
    """One struct member. ``ctype``: ``double``, ``int`` or ``const double *`` (an array
    the Python side owns); ``length``: "" for a scalar, else the array length as a
    product of integers and :data:`CONSTANTS` names (``"CRANE_NQ * CRANE_NQ"``);
    ``fill(model)``: its value (crane_model only)."""

    name: str
    ctype: str
    length: str = ""
    fill: Callable[[Any], Any] | None = None
    comment: str = ""


# ---- how a crane_model value comes from a CraneModel --------------------------------
def par(name: str) -> Callable:
    """The resolved parameter ``name`` (CraneModel.par); the C start fills these fields
    from its parameter vector by the generated CRANE_FILL_PARAMETERS (crane_layout.h)."""
    fill = lambda m: m.par[name]      # noqa: E731
    fill.parameter = name
    return fill


def parameter_fields(struct) -> list[tuple[str, str, str]]:
    """(field, C type, parameter name) of the fields that are one parameter each."""
    return [(f.name, f.ctype, f.fill.parameter) for f in struct
            if isinstance(f, Field) and f.fill is not None and hasattr(f.fill, "parameter")]


def attr(name: str) -> Callable:
    """The CraneModel attribute ``name``."""
    return lambda m: getattr(m, name)


def const(value) -> Callable:
    return lambda m: value


def snapshot(name: str) -> Callable:
    """A float64 C-contiguous copy of the CraneModel array ``name`` (later changes of
    the model's array do not reach the kernel)."""
    return lambda m: np.array(getattr(m, name), dtype=np.float64, order="C")


def shared(name: str) -> Callable:
    """The CraneModel array ``name`` itself (filled in place later by the simulator)."""
    return lambda m: getattr(m, name)


def by_coordinate(name: str, k: int | None = None) -> Callable:
    """The dict ``{coordinate: value}`` (entry ``k`` of tuple values) as CRANE_NQ values, 0 elsewhere."""
    def fill(m):
        out = [0.0] * M.N_Q
        for i, v in getattr(m, name).items():
            out[i] = v if k is None else v[k]
        return out
    return fill


def padded(get: Callable) -> Callable:
    """A list of coordinate indices, padded with zeros to CRANE_NQ entries."""
    return lambda m: [int(i) for i in get(m)] + [0] * (M.N_Q - len(get(m)))


def pad_area(m) -> float:
    v = m.par
    return v["support.pad_area_tyre"] if v["support.mode"] == 1 else v["support.pad_area_outrigger"]


D, I, P = "double", "int", "const double *"
NQ = "CRANE_NQ"

#: (name, value, comment): #defines of crane_layout.h
CONSTANTS: tuple[tuple[str, int, str], ...] = (
    ("CRANE_NQ", M.N_Q, "generalized coordinates"),
    ("CRANE_NX", M.N_X, "state: q, qd, l_u, v_w, E_diss, E_in"),
    ("CRANE_NGEN", M.N_GEN, "generators of the generated kinematics"),
    ("CRANE_NU", len(INPUTS), "inputs (signals.INPUTS order)"),
    ("CRANE_I_LU", M.I_LU, "state index: unstretched rope length"),
    ("CRANE_I_VW", M.I_VW, "state index: winch speed"),
    ("CRANE_I_ED", M.I_ED, "state index: dissipated energy"),
    ("CRANE_I_EI", M.I_EI, "state index: input energy"),
    ("CRANE_NOUT", len(OUTPUTS), "outputs (signals.OUTPUTS order)"),
)

CRANE_MODEL: tuple = (
    "arrays owned by the Python object that filled the struct",
    Field("p", P, fill=snapshot("p"), comment="kinematic vector, P_NAMES order (model.kinematic_vector)"),
    Field("W", P, fill=snapshot("W"), comment="CRANE_NGEN x CRANE_NGEN moment matrix (CraneModel.W)"),
    Field("M_chassis", P, fill=snapshot("M_chassis"), comment="CRANE_NQ x CRANE_NQ constant chassis mass matrix"),
    Field("C_modal", P, fill=shared("C_modal"),
          comment="CRANE_NQ x CRANE_NQ damping per mode (CraneModel.C_modal)"),
    "drives",
    Field("lo", D, NQ, by_coordinate("limits", 0), "CraneModel.limits: lower"),
    Field("hi", D, NQ, by_coordinate("limits", 1), "CraneModel.limits: upper"),
    Field("accel", D, NQ, by_coordinate("accel"), "CraneModel.accel"),
    Field("tau", D, fill=attr("tau"), comment="drive.time_constant"),
    Field("hoist_max_accel", D, fill=par("hoist.max_accel"), comment="winch follower"),
    Field("rope_min", D, fill=const(M.ROPE_MIN), comment="model.ROPE_MIN"),
    Field("rope_max", D, fill=const(M.ROPE_MAX), comment="model.ROPE_MAX"),
    "supports",
    Field("k_sup", D, fill=attr("k_sup")),
    Field("c_sup", D, fill=attr("c_sup")),
    "rope and lead line",
    Field("m_hook_load", D, fill=attr("m_hook_load")),
    Field("rope_EA", D, fill=par("hoist.rope_EA")),
    Field("rope_dead", D, fill=par("hoist.dead_length")),
    Field("rope_zeta", D, fill=par("hoist.damping_ratio")),
    Field("drum", D, "3", lambda m: [float(d) for d in m.drum]),
    Field("lead_ref", D, fill=attr("lead_ref"), comment="CraneModel.lead_ref: lead-line length at the start"),
    "load-ground contact",
    Field("ground_contact_z", D, fill=attr("ground_contact_z")),
    Field("ground_k", D, fill=par("load.ground_stiffness")),
    Field("ground_c", D, fill=par("load.ground_damping")),
    Field("ground_mu", D, fill=par("load.friction_coefficient")),
    "wind",
    Field("air_density", D, fill=par("environment.air_density")),
    Field("wind_cos", D, fill=lambda m: math.cos(m.par["wind.direction"])),
    Field("wind_sin", D, fill=lambda m: math.sin(m.par["wind.direction"])),
    Field("wind_load_area", D, fill=par("wind.load_area")),
    Field("wind_boom_area", D, fill=par("wind.boom_area")),
    "friction",
    Field("slew_friction", D, fill=par("slew.friction_torque")),
    Field("slew_viscous", D, fill=par("slew.viscous")),
    Field("luff_friction", D, fill=par("luff.friction_torque")),
    Field("tele_friction", D, fill=par("telescope.friction_force")),
    Field("hoist_friction", D, fill=par("hoist.friction_force")),
    Field("rolling_resistance", D, fill=par("travel.rolling_resistance")),
    Field("weight", D, fill=attr("weight")),
    Field("eps_rot", D, fill=const(F.EPS_ROT), comment="forces.EPS_ROT"),
    Field("eps_lin", D, fill=const(F.EPS_LIN), comment="forces.EPS_LIN"),
    Field("eps_slide", D, fill=const(getattr(F, "EPS_SLIDE", F.EPS_LIN)),
          comment="forces.EPS_SLIDE: load sliding on the ground"),
    Field("damping_ramp", D, fill=const(getattr(F, "DAMPING_RAMP", 0.0)),
          comment="forces.DAMPING_RAMP: contact dampers ramp in over it"),
    "numerics",
    Field("max_step", D, fill=par("solver.max_step"), comment="solver.max_step"),
    "outputs and the support-lift checks of CraneSimulator.step (crane_outputs.c)",
    Field("bearing_stiffness", D, fill=par("bearing.stiffness")),
    Field("bearing_beta", D, fill=par("bearing.damping_beta"), comment="bearing.damping_beta"),
    Field("max_lift", D, fill=par("stability.max_lift")),
    Field("tip_lift", D, fill=par("stability.tip_lift")),
    Field("q8_unloaded", D, fill=attr("q8_unloaded"), comment="CraneModel.q8_unloaded: the paper's zero of q8"),
    Field("pad_area", D, fill=pad_area, comment="support.pad_area_* of the support mode"),
    Field("allowable_pressure", D, fill=par("ground.allowable_pressure")),
    Field("weight_self", D, fill=attr("weight_self")),
    Field("weight_hook_load", D, fill=attr("weight_hook_load")),
    "modes and indices",
    Field("hoist_mode", I, fill=attr("hoist_mode")),
    Field("falls", I, fill=attr("falls")),
    Field("tyres", I, fill=lambda m: bool(m.tyres)),
    Field("slew_mode", I, fill=par("slew.mode")),
    Field("luff_mode", I, fill=par("luff.mode")),
    Field("tele_mode", I, fill=par("telescope.mode")),
    Field("travel_mode", I, fill=par("travel.mode")),
    Field("g_origin", I, fill=const(M.G_ORIGIN)),
    Field("g_tip", I, fill=const(M.G_TIP)),
    Field("g_load", I, fill=const(M.G_LOAD)),
    Field("g_boom_mid", I, fill=const(M.G_BOOM_MID)),
    Field("n_kin", I, fill=lambda m: len(m.drives.kinematic)),
    Field("n_free", I, fill=lambda m: len(m.drives.free)),
    Field("kin", I, NQ, padded(lambda m: m.drives.kinematic), "kinematic coordinates, n_kin of them"),
    Field("free_", I, NQ, padded(lambda m: m.drives.free), "free coordinates, n_free of them"),
)

#: the diagnostics dict of CraneModel.evaluate(x, u, diagnostics=True)
CRANE_DIAG: tuple = (
    Field("M", D, "CRANE_NQ * CRANE_NQ"),
    Field("Q", D, NQ), Field("h", D, NQ), Field("drive", D, NQ),
    Field("r", D, "CRANE_NGEN * 3"), Field("vel", D, "CRANE_NGEN * 3"),
    Field("support", D, "4"),
    Field("V", D), Field("T", D), Field("rope", D), Field("lc", D), Field("dlc", D),
    Field("on_ground", I), Field("at_stop", I),
)

CRANE_ADVANCE_INFO: tuple = (
    Field("lift", D, comment="largest support lift -min(q0..q3) of the new state"),
    Field("index", I, comment="see the result codes"),
    Field("n_sub", I, comment="RK4 sub-steps taken"),
    "First stage same as last: the outputs evaluate x' = f(x, u) at the new state; the next "
    "advance() takes it as its first RK4 stage if its x and u are the same bits (then the "
    "result is identical, one evaluation cheaper). Zero = empty.",
    Field("reuse_valid", I, comment="reuse_* hold a non-singular evaluation"),
    Field("reused", I, comment="this advance() took its first stage from the cache"),
    Field("reuse_x", D, "CRANE_NX"), Field("reuse_u", D, "CRANE_NU"), Field("reuse_xdot", D, "CRANE_NX"),
)

#: C struct name -> its description (header order)
STRUCTS = {"crane_model": CRANE_MODEL, "crane_diag": CRANE_DIAG, "crane_advance_info": CRANE_ADVANCE_INFO}

#: drive modes (CRANE_*: hoist_mode, slew_mode, ...; model.KINEMATIC, ...)
MODES: tuple[tuple[str, int, str], ...] = (
    ("KINEMATIC", M.KINEMATIC, "speed command followed, rigid rope"),
    ("FORCE", M.FORCE, "force or torque input"),
    ("ELASTIC", M.ELASTIC, "elastic rope paid out by the winch"),
)

#: crane_advance results (CRANE_ADVANCE_*): < 0 a failed step (the state is kept), >= 0 success flags
ADVANCE_CODES: tuple[tuple[str, int, str], ...] = (
    ("BAD_INPUT", -1, "info->index: the first non-finite input"),
    ("NON_FINITE", -2, "the solution became non-finite"),
    ("LIFT", -3, "info->index, info->lift: a support lifted beyond max_lift"),
    ("BAD_STEP", -4, "h is not a positive finite number"),
    ("TIPPED", 1, "success flag: the stability.tipped latch is set"),
    ("OUTPUTS_NAN", 2, "success flag: an output is not finite"),
)

#: crane_check_step results (CRANE_CHECK_*), in the order the checks are made
CHECK_CODES: tuple[tuple[str, int, str], ...] = (
    ("OK", 0, "the step may run"),
    ("STEP_SIZE", 1, "h is not a positive finite number"),
    ("TIME", 2, "t is not where the last step ended"),
    ("INPUT", 3, "*bad: the first input not finite or outside [lower, upper]"),
    ("ARGUMENT", 4, "n_u < 0, or inputs missing"),
)


# ---- derived: lengths, the ABI tag, ctypes twins, the fill ---------------------------
_CONST = {name: value for name, value, _ in CONSTANTS}


def fields(struct: tuple) -> list[Field]:
    """The fields of a struct description (its comments left out)."""
    return [f for f in struct if isinstance(f, Field)]


def length(f: Field) -> int:
    """Number of elements of ``f`` (1 for a scalar)."""
    n = 1
    for factor in f.length.split("*") if f.length else ():
        factor = factor.strip()
        n *= _CONST[factor] if factor in _CONST else int(factor)
    return n


def abi_text(structs: dict | None = None) -> str:
    """Everything the library and this package must agree on, as text: the revision,
    the constants, the structs' fields with their resolved types and lengths, the
    result codes, the step tolerance and the signal names in order."""
    lines = [f"revision {REVISION}", f"step_time_tolerance {STEP_TIME_TOLERANCE!r}"]
    lines += [f"constant {n} {v}" for n, v, _ in CONSTANTS]
    for name, struct in (structs or STRUCTS).items():
        lines.append(f"struct {name}")
        lines += [f"  {f.ctype} {f.name}[{length(f) if f.length else ''}]" for f in fields(struct)]
    lines += [f"mode {n} {v}" for n, v, _ in MODES]
    lines += [f"advance {n} {v}" for n, v, _ in ADVANCE_CODES]
    lines += [f"check {n} {v}" for n, v, _ in CHECK_CODES]
    lines += [f"input {i} {s.name}" for i, s in enumerate(INPUTS)]
    lines += [f"output {i} {s.name}" for i, s in enumerate(OUTPUTS)]
    return "\n".join(lines) + "\n"


def abi_tag(structs: dict | None = None) -> int:
    """CRC-32 of :func:`abi_text`, as a positive C int (an ABI tag, not a digest)."""
    return zlib.crc32(abi_text(structs).encode()) & 0x7FFFFFFF


ABI_TAG = abi_tag()

_CTYPES = {D: ctypes.c_double, I: ctypes.c_int, P: ctypes.c_void_p}


def structure(name: str) -> type:
    """The ctypes twin of ``struct name``, built from its description."""
    members = []
    for f in fields(STRUCTS[name]):
        t = _CTYPES[f.ctype]
        members.append((f.name, t * length(f) if f.length else t))
    return type(f"_{name}", (ctypes.Structure,), {"_fields_": members, "__doc__": f"ctypes twin of struct {name}"})


def fill_model(model, struct) -> dict[str, np.ndarray]:
    """Fill the ctypes ``struct crane_model`` from ``model`` by :data:`CRANE_MODEL`;
    returns the arrays its pointers point to (keep them alive while it is used)."""
    arrays = {}
    for f in fields(CRANE_MODEL):
        value = f.fill(model)
        if f.ctype == P:
            if not (isinstance(value, np.ndarray) and value.dtype == np.float64 and value.flags.c_contiguous):
                raise ValueError(f"crane_model.{f.name}: CraneModel array must be C-contiguous float64")
            arrays[f.name] = value
            setattr(struct, f.name, value.ctypes.data)
        elif f.length:
            conv = float if f.ctype == D else int
            getattr(struct, f.name)[:] = [conv(v) for v in value]
        else:
            setattr(struct, f.name, float(value) if f.ctype == D else int(value))
    return arrays
