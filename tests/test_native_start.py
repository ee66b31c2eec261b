"""The crane's start in C (native_src/crane_statics.c, crane_damping.c, crane_substep.c)
against the Python model it mirrors: statics.initial_state, unloaded_static_state,
modal_damping.modal_damping_matrix and substep.choose_sub_step.

The C files are compiled with the rest of the native sources into a temporary library
(ours with gcc -O2 -Wall -Wextra -Werror) and called through ctypes on a store made by
crane_model_new. The Python side runs on the native evaluation (NativeStepper), the same
equations as the C; both see the same parameters.

Cases: the defaults, every shipped scenario, a matrix of the modes, and 120 random
parameter sets (both support modes, drive modes, hoist modes 0/1/2, lift cases 1-4,
stiffnesses over a decade, loads up to and beyond the tipping load, so that the
statics' fallback is reached: the test logs which cases reach it in Python).

Each stage is compared from the same input (Python's result of the stage before), so
that a difference is the stage's own:

- x0 within 1e-9 of each coordinate's scale (max(|x0_i|, 1 mm)), the same refusals
  with the same messages;
- C_modal within 1e-9 of its largest entry; where the eigenproblem has a round-off
  degenerate cluster (two modes whose omega^2 differ by less than 1e-12 of the
  largest: the basis within it is arbitrary, and so is the split of the damping
  between its modes), the difference is bounded by what the cluster can contribute;
- the sub-step within 1e-9 relative, with the same cause.

The whole chain (C's own x0 into C's damping and sub-step, as crane_sim_initialize
runs it) is compared with CraneSimulator.initialize too. Its C_modal is held to Python's
modal_damping_matrix at C's x0: modal_damping_matrix itself moves by up to 2e-9 of its
largest entry when x0 moves within the statics' round-off floor (1e-18 .. 1e-13, the
difference between any two Newton solutions), so no C (nor a second Python with another
LAPACK) can follow Python's C_modal closer than that from its own x0.
"""
from __future__ import annotations

import ctypes
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from crane_cosim.scenario_files import load_scenario
from native_objects import native_library
from tools import need_tool
from truck_crane import native_build, scenarios, statics
from truck_crane import linearize, modal_damping, substep
from truck_crane.model import N_Q, CraneModel
from truck_crane.native import NativeStepper
from truck_crane.parameters import PARAMETERS, ParameterError, default_parameters, resolve_parameters
from truck_crane.simulator import CraneSimulator

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "fmu_src" / "truck_crane"
NATIVE = PKG / "native_src"
OURS = ("crane_linalg.c", "crane_powell.c", "crane_statics.c", "crane_damping.c", "crane_substep.c")
# the C start's other sources (crane_params.c, crane_build.c and what they use)
START = ("crane_params.c", "crane_build.c", "crane_format.c", "crane_checks.c")
STRICT = ["-O2", "-Wall", "-Wextra", "-Werror", "-std=c99", "-fPIC", "-ffp-contract=off", "-fno-fast-math"]
NAMES = list(PARAMETERS)
#: the sub-step of a run limited by a growing mode (Re lambda > 0): see test_rk4_step_limit
UNSTABLE_RTOL = 1e-4
DEFAULTS = default_parameters()
vp = ctypes.c_void_p


def _sources() -> tuple[list[Path], list[Path]]:
    others = [Path(p) for p in native_build.SOURCES]
    others += [NATIVE / f for f in START if (NATIVE / f).exists() and NATIVE / f not in others]
    return others, [NATIVE / f for f in OURS]


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    # the session's one compile of the crane's C (tests/native_objects.py): our files
    # with -O2 -Wall -Wextra -Werror, no contraction
    built = native_library(tmp_path_factory.getbasetemp())
    assert set(_sources()[0] + _sources()[1]) <= set(native_build.STANDALONE_SOURCES)
    return built.cc, built.folder, list(built.objects), built.lib


@pytest.fixture(scope="module")
def lib(build):
    lib = ctypes.CDLL(str(build[3]))
    lib.crane_model_new.restype = vp
    lib.crane_model_new.argtypes = [vp, ctypes.c_char_p, ctypes.c_size_t]
    lib.crane_model_free.argtypes = [vp]
    lib.crane_model_size.restype = lib.crane_model_store_size.restype = ctypes.c_int
    lib.crane_initial_state.argtypes = [vp, vp, vp, ctypes.c_char_p, ctypes.c_size_t]
    lib.crane_unloaded_q8.argtypes = [vp, vp, ctypes.c_char_p, ctypes.c_size_t]
    lib.crane_modal_damping.argtypes = [vp, vp, ctypes.c_char_p, ctypes.c_size_t]
    lib.crane_choose_sub_step.argtypes = [vp, vp, vp, ctypes.c_char_p, ctypes.c_size_t,
                                          ctypes.c_char_p, ctypes.c_size_t]
    lib.crane_sub_step_warning.argtypes = [vp, ctypes.c_double, ctypes.c_char_p, ctypes.c_char_p,
                                           ctypes.c_size_t]
    lib.crane_rk4_step_limit.restype = ctypes.c_double
    lib.crane_rk4_step_limit.argtypes = [ctypes.c_double, ctypes.c_double]

    class Store(ctypes.Structure):       # struct crane_model_store (crane_build.h)
        _fields_ = [("m", ctypes.c_char * lib.crane_model_size()), ("p", ctypes.c_double * 49),
                    ("W", ctypes.c_double * 225), ("M_chassis", ctypes.c_double * 324),
                    ("C_modal", ctypes.c_double * 324), ("par", vp), ("n_kin_slack", ctypes.c_int),
                    ("n_free_slack", ctypes.c_int), ("kin_slack", ctypes.c_int * 18),
                    ("free_slack", ctypes.c_int * 18)]
    assert ctypes.sizeof(Store) == lib.crane_model_store_size()
    lib.Store = Store
    return lib


class CStart:
    """A crane_model_store for one parameter set and the C start's calls on it."""

    def __init__(self, lib, params: dict):
        self.lib, v = lib, resolve_parameters(params)
        par = np.array([float(v[n]) for n in NAMES])
        msg = ctypes.create_string_buffer(1024)
        self.s = lib.crane_model_new(par.ctypes.data, msg, 1024)
        assert self.s, msg.value
        self.store = lib.Store.from_address(self.s)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.lib.crane_model_free(self.s)

    def initial_state(self):
        x, u, msg = np.zeros(40), np.zeros(14), ctypes.create_string_buffer(1024)
        rc = self.lib.crane_initial_state(self.s, x.ctypes.data, u.ctypes.data, msg, 1024)
        return (x, u) if rc == 0 else msg.value.decode()

    def unloaded_q8(self):
        q8, msg = ctypes.c_double(), ctypes.create_string_buffer(1024)
        rc = self.lib.crane_unloaded_q8(self.s, ctypes.byref(q8), msg, 1024)
        return q8.value if rc == 0 else msg.value.decode()

    def modal_damping(self, x):
        msg = ctypes.create_string_buffer(1024)
        x = np.ascontiguousarray(x, dtype=float)
        assert self.lib.crane_modal_damping(self.s, x.ctypes.data, msg, 1024) == 0, msg.value
        return np.array(self.store.C_modal).reshape(N_Q, N_Q)

    def set_C_modal(self, C):
        self.store.C_modal[:] = np.asarray(C, dtype=float).ravel().tolist()

    def sub_step(self, x):
        h, cause, msg = ctypes.c_double(), ctypes.create_string_buffer(128), ctypes.create_string_buffer(1024)
        x = np.ascontiguousarray(x, dtype=float)
        rc = self.lib.crane_choose_sub_step(self.s, x.ctypes.data, ctypes.byref(h), cause, 128, msg, 1024)
        assert rc == 0, msg.value
        return h.value, cause.value.decode()


# ---- parameter sets --------------------------------------------------------------------
def scenario_parameters() -> dict[str, dict]:
    out = {f"toml:{p.stem}": dict(load_scenario(p).parameters) for p in sorted((ROOT / "scenarios").glob("*.toml"))}
    made = [scenarios.table1_case(c) for c in (1, 2, 3)] + [scenarios.paper_case(c) for c in (1, 2)]
    made += [scenarios.slew_90(), scenarios.luff_and_telescope(), scenarios.pick_and_carry(),
             scenarios.overload_liftoff()]
    out.update({f"scenario:{s.name}": dict(s.parameters) for s in made})
    return out


MODES = {
    "default": {},
    "case2": {"load.lift_case": 2}, "case3": {"load.lift_case": 3}, "case4": {"load.lift_case": 4},
    "force_hoist": {"hoist.mode": 1}, "force_hoist_case4": {"hoist.mode": 1, "load.lift_case": 4},
    "rigid_rope": {"hoist.mode": 0}, "rigid_rope_case4": {"hoist.mode": 0, "load.lift_case": 4},
    "tyres": {"support.mode": 1}, "tyres_force_travel": {"support.mode": 1, "travel.mode": 1},
    "all_free": {"support.mode": 1, "travel.mode": 1, "slew.mode": 1, "luff.mode": 1, "telescope.mode": 1,
                 "hoist.mode": 1},
    "no_load": {"load.mass": 0.0},
    "stiff": {"boom.EI_vertical": 1e12, "chassis.front_beam_EI": 1e13},       # a tiny sub-step
    "overdamped_ground": {"load.lift_case": 2, "load.ground_damping": 5e6},
    "near_tipping": {"load.mass": 14410.555387345725, "luff.angle_start": 0.12166290895537965,
                     "boom.length_start": 13.995244730532772, "slew.angle_start": -1.5336689769721048,
                     "hoist.mode": 1, "hoist.rope_length_start": 2.441639943239328},
    "tipping": {"load.mass": 21649.07422189737, "luff.angle_start": 0.35995856525898207,
                "boom.length_start": 9.606520087751269, "slew.angle_start": 3.007522644583249,
                "hoist.mode": 1, "hoist.rope_length_start": 4.1174487776875015},
    # Newton stalls, hybr finds the crane on two supports, and the start goes on from there
    "stalled_then_hybr": {"load.mass": 31471.79043757994, "luff.angle_start": 1.189900749199901,
                          "boom.length_start": 14.70306646738477, "slew.angle_start": 1.2343182869454292,
                          "support.mode": 1, "hoist.rope_length_start": 1.3278157620920996},
    "side_lifted": {"load.mass": 1839.4872268206263, "luff.angle_start": 0.2272861992669107,
                    "boom.length_start": 9.917987167235664, "slew.angle_start": 0.23662130925947267,
                    "hoist.mode": 1, "hoist.rope_length_start": 5.786471836267687},
}

STIFFNESSES = ("ground.stiffness", "tyre.stiffness", "outrigger.stiffness", "chassis.front_beam_EI",
               "chassis.rear_beam_EI", "chassis.long_beam_EI", "chassis.torsion_stiffness",
               "bearing.stiffness", "boom.EI_vertical", "boom.EI_horizontal", "hoist.rope_EA",
               "load.ground_stiffness")


def random_parameters(rng) -> dict:
    """A valid parameter set: the modes at random, stiffnesses x0.3..3, loads from none
    to beyond the tipping load."""
    p = {"support.mode": int(rng.integers(0, 2))}
    if p["support.mode"] == 1:
        p["travel.mode"] = int(rng.integers(0, 2))
    for k in ("slew.mode", "luff.mode", "telescope.mode"):
        p[k] = int(rng.integers(0, 2))
    p["hoist.mode"] = int(rng.integers(0, 3))
    p["load.lift_case"] = int(rng.choice([1, 4])) if p["hoist.mode"] == 0 else int(rng.integers(1, 5))
    p["load.mass"] = float(rng.choice([0.0, rng.uniform(0, 6000), rng.uniform(6000, 25000)], p=[0.1, 0.6, 0.3]))
    p["luff.angle_start"] = float(rng.uniform(0.2, 1.25))
    p["boom.length_start"] = float(rng.uniform(8.0, 18.0))
    p["slew.angle_start"] = float(rng.uniform(-3.2, 3.2))
    p["hoist.rope_length_start"] = float(rng.uniform(1.0, 6.0))
    for k in STIFFNESSES:
        if rng.random() < 0.5:
            p[k] = float(DEFAULTS[k] * math.exp(rng.uniform(math.log(0.3), math.log(3.0))))
    for k in ("chassis.damping_ratio", "bearing.damping_ratio", "boom.damping_ratio"):
        if rng.random() < 0.3:
            p[k] = float(rng.choice([0.0, rng.uniform(0, 0.1)]))
    if rng.random() < 0.3:
        p["load.ground_damping"] = float(rng.choice([0.0, rng.uniform(1e4, 5e6)]))
    if rng.random() < 0.3:
        p["hoist.falls"] = int(rng.integers(1, 9))
    if p["load.lift_case"] == 2:
        w = (p["load.mass"] + DEFAULTS["load.hook_mass"]) * DEFAULTS["environment.gravity"]
        p["load.initial_rope_force"] = float(rng.uniform(0, 1) * w)
    return p


def all_cases() -> dict[str, dict]:
    cases = dict(MODES)
    cases.update(scenario_parameters())
    rng = np.random.default_rng(20261224)
    cases.update({f"random{k}": random_parameters(rng) for k in range(120)})
    return cases


CASES = all_cases()


# ---- the Python side -------------------------------------------------------------------
class Reference:
    """Python's start for one parameter set, stage by stage; records whether the statics
    reached the scipy fallback."""

    def __init__(self, params):
        self.params = params
        self.model = CraneModel(params)
        self.st = NativeStepper(self.model)

    def initial_state(self, monkeypatch=None):
        calls = []
        real = statics._scipy_root

        def spy(*args, **kw):
            calls.append(args[3])
            return real(*args, **kw)
        statics._scipy_root = spy
        try:
            x, u = statics.initial_state(self.model, self.st.evaluate)
            out = (x, u)
        except (statics.EquilibriumError, ParameterError) as exc:
            out = str(exc)
        finally:
            statics._scipy_root = real
        return out, calls


def x_scale(x):
    return np.maximum(np.abs(x), 1e-3)


def undetermined_damping(model, st, x0) -> float:
    """The largest entry that modes of a round-off degenerate cluster (omega^2 within
    1e-12 of the largest of each other) can put into C_modal: within such a cluster the
    eigenvectors, and so their damping ratios, are any basis (numpy's choice and
    Jacobi's differ); each mode contributes 2 zeta omega M phi phi^T M, zeta at most the
    sum of the groups' ratios."""
    coords = model.drives.free
    K, M, _ = linearize.stiffness_and_mass(model, x0, coords, h=1e-6, evaluate=st.evaluate)
    Li = np.linalg.inv(np.linalg.cholesky(M))
    w2, Y = np.linalg.eigh(Li @ K @ Li.T)
    Phi = Li.T @ Y
    tol = 1e-12 * np.max(np.abs(w2))
    near = np.zeros(len(w2), bool)
    near[1:] |= np.diff(w2) < tol
    near[:-1] |= np.diff(w2) < tol
    z_max = sum(float(model.par[p]) for p, _ in modal_damping.GROUPS)
    MPhi = M @ Phi
    return float(sum(2 * z_max * math.sqrt(max(w2[j], 0.0)) * np.max(np.abs(MPhi[:, j])) ** 2
                     for j in np.flatnonzero(near)))


def exact_damping(model, x0, evaluate, digits=40):
    """modal_damping_matrix in 40-digit arithmetic (mpmath) from the same double K, M
    and K_e: the result the double computations approximate."""
    import mpmath as mp
    mp.mp.dps = digits
    coords = model.drives.free
    K, M, _ = linearize.stiffness_and_mass(model, x0, coords, h=1e-6, evaluate=evaluate)
    n = len(coords)
    Mm = mp.matrix(M.tolist())
    Li = mp.inverse(mp.cholesky(Mm))
    S = Li * mp.matrix(K.tolist()) * Li.T
    w2, Y = mp.eigsy((S + S.T) / 2)
    Phi = Li.T * Y
    zeta = [mp.mpf(0)] * n
    for par, names in modal_damping.GROUPS:
        z_e = float(model.par[par])
        if z_e == 0.0:
            continue
        Ke = mp.matrix(modal_damping.group_stiffness(model, names, coords, np.asarray(x0[:N_Q])).tolist())
        for j in range(n):
            share = (Phi[:, j].T * Ke * Phi[:, j])[0] / w2[j] if w2[j] > 0 else mp.mpf(0)
            zeta[j] += z_e * min(max(share, 0), 1)
    MPhi = Mm * Phi
    c = [2 * zeta[j] * mp.sqrt(max(w2[j], 0)) for j in range(n)]
    C = np.zeros((N_Q, N_Q))
    for a in range(n):
        for b in range(n):
            C[coords[a], coords[b]] = float(mp.fsum(MPhi[a, k] * c[k] * MPhi[b, k] for k in range(n)))
    return C


# ---- the comparisons ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def results(lib):
    """Every case through both starts, stage by stage (computed once for the tests)."""
    out = {}
    for name, params in CASES.items():
        ref = Reference(params)
        py, fallback = ref.initial_state()
        r = dict(params=params, fallback=fallback, py=py)
        with CStart(lib, params) as c:
            r["c"] = c.initial_state()
            if not isinstance(py, str):
                x = py[0].copy()
                if ref.model.hoist_mode == 0:           # the simulator's rigid rope: l_w = q13
                    x[36], x[37] = x[13], -x[N_Q + 13]
                x0 = x.copy()
                x0[N_Q:2 * N_Q] = 0.0
                r["q8"] = (c.unloaded_q8(), _py_q8(ref.model))
                C_py = modal_damping.modal_damping_matrix(ref.model, x0, ref.st.evaluate)[0]
                r["C"] = (c.modal_damping(x0), C_py, undetermined_damping(ref.model, ref.st, x0))
                ref.model.C_modal[...] = C_py            # the stepper reads this array
                c.set_C_modal(C_py)
                r["h"] = (c.sub_step(x), python_sub_step(ref.model, x, ref.st))
        out[name] = r
    return out


def python_sub_step(model, x, st):
    """choose_sub_step, and whether a growing mode (Re lambda > 0) limits it"""
    seen = []
    real = substep.rk4_step_limits

    def spy(lam):
        out = real(lam)
        seen.append((np.asarray(lam), out))
        return out
    substep.rk4_step_limits = spy
    try:
        h, cause = substep.choose_sub_step(model, x, st)
    finally:
        substep.rk4_step_limits = real
    lam, lim = seen[-1]
    growing = bool(np.any((substep.STABILITY_MARGIN * lim == h) & (lam.real > 0)))
    return h, cause, growing


def _py_q8(model):
    try:
        return float(statics.unloaded_static_state(model)[0][8])
    except (statics.EquilibriumError, ParameterError) as exc:
        return str(exc)


def test_cases_cover_the_modes_and_the_fallback(results):
    params = [r["params"] for r in results.values()]
    full = [{**DEFAULTS, **p} for p in params]
    for key, values in (("support.mode", {0, 1}), ("hoist.mode", {0, 1, 2}), ("load.lift_case", {1, 2, 3, 4}),
                        ("slew.mode", {0, 1}), ("luff.mode", {0, 1}), ("telescope.mode", {0, 1}),
                        ("travel.mode", {0, 1})):
        assert {int(v[key]) for v in full} == values, key
    reached = {name: r["fallback"] for name, r in results.items() if r["fallback"]}
    print(f"\n{len(results)} cases; {len(reached)} reach statics' scipy fallback in Python:")
    for name, why in reached.items():
        outcome = results[name]["py"]
        print(f"  {name}: Newton {why!r} -> {'refused' if isinstance(outcome, str) else 'solved'}")
    assert len(reached) >= 10
    assert any(w == ["a side lifted"] for w in reached.values())        # Newton on two supports
    assert any(w != ["a side lifted"] and not isinstance(results[n]["py"], str) for n, w in reached.items())
    assert any(isinstance(results[n]["py"], str) and "no static equilibrium" in results[n]["py"]
               for n in reached)


@pytest.mark.parametrize("name", sorted(CASES))
def test_initial_state(results, name):
    r = results[name]
    py, c = r["py"], r["c"]
    if isinstance(py, str) or isinstance(c, str):
        assert c == py                      # the same refusal, message for message
        return
    assert np.all(np.abs(c[0] - py[0]) <= 1e-9 * x_scale(py[0]))
    assert np.array_equal(c[1], py[1])
    q8_c, q8_py = r["q8"]
    if isinstance(q8_py, str):
        assert q8_c == q8_py
    else:
        assert abs(q8_c - q8_py) <= 1e-9 * max(abs(q8_py), 1e-3)


@pytest.mark.parametrize("name", sorted(CASES))
def test_modal_damping(results, name):
    r = results[name]
    if "C" not in r:
        pytest.skip("no static state (both refuse: test_initial_state)")
    C_c, C_py, undetermined = r["C"]
    big = np.max(np.abs(C_py))
    assert np.array_equal(C_c, C_c.T)
    if np.max(np.abs(C_c - C_py)) <= 1e-9 * big:
        return
    if undetermined > 0.0:
        assert np.max(np.abs(C_c - C_py)) <= 1e-9 * big + undetermined
        return
    # numpy's explicit inverse of L loses digits on stiffnesses of 1e13: then C must be
    # within 1e-9 of the exact result for the same K, M, K_e, and nearer to it than numpy
    model = CraneModel(r["params"])
    x0 = r["py"][0].copy()
    x0[N_Q:2 * N_Q] = 0.0
    exact = exact_damping(model, x0, NativeStepper(model).evaluate)
    assert np.max(np.abs(C_c - exact)) <= 1e-9 * big
    assert np.max(np.abs(C_c - exact)) < np.max(np.abs(C_py - exact))


@pytest.mark.parametrize("name", sorted(CASES))
def test_sub_step(results, name):
    r = results[name]
    if "h" not in r:
        pytest.skip("no static state (both refuse: test_initial_state)")
    (h_c, cause_c), (h_py, cause_py, growing) = r["h"]
    assert cause_c == cause_py
    assert abs(h_c - h_py) <= (UNSTABLE_RTOL if growing else 1e-9) * h_py


def test_worst_deviations(results):
    """Prints the largest deviations of each stage (figures for the report)."""
    dx = dC = dh = 0.0
    n = {"refused": 0, "compared": 0, "degenerate": 0}
    for r in results.values():
        if isinstance(r["py"], str):
            n["refused"] += 1
            continue
        n["compared"] += 1
        dx = max(dx, float(np.max(np.abs(r["c"][0] - r["py"][0]) / x_scale(r["py"][0]))))
        C_c, C_py, und = r["C"]
        dC = max(dC, float(np.max(np.abs(C_c - C_py)) / np.max(np.abs(C_py))))
        n["degenerate"] += und > 0
        (h_c, _), (h_py, _, growing) = r["h"]
        if growing:
            n["growing"] = n.get("growing", 0) + 1
            dh_g = max(n.get("dh_growing", 0.0), abs(h_c - h_py) / h_py)
            n["dh_growing"] = float(f"{dh_g:.2e}")
        else:
            dh = max(dh, abs(h_c - h_py) / h_py)
    print(f"\n{n}; worst: x0 {dx:.2e} of scale, C_modal {dC:.2e} of largest, sub-step {dh:.2e}")
    assert n["compared"] >= 100


def test_whole_start_matches_simulator_initialize(lib):
    """crane_sim_initialize's order on C's own results against CraneSimulator.initialize."""
    rng = np.random.default_rng(7)
    cases = [MODES[k] for k in ("default", "case2", "case3", "case4", "rigid_rope", "all_free")]
    cases += [random_parameters(rng) for _ in range(12)]
    worst_C = 0.0
    for params in cases:
        try:
            sim = CraneSimulator(params)
            sim.initialize()
        except (statics.EquilibriumError, ParameterError) as exc:
            with CStart(lib, params) as c:
                assert c.initial_state() == str(exc)
            continue
        with CStart(lib, params) as c:
            x, u = c.initial_state()
            if sim.model.hoist_mode == 0:
                x[36], x[37] = x[13], -x[N_Q + 13]
            q8 = x[8] if int(sim.model.par["load.lift_case"]) == 4 else c.unloaded_q8()
            x0 = x.copy()
            x0[N_Q:2 * N_Q] = 0.0
            C = c.modal_damping(x0)
            h, cause = c.sub_step(x)
        assert np.all(np.abs(x - sim.x) <= 1e-9 * x_scale(sim.x))
        assert abs(q8 - sim.model.q8_unloaded) <= 1e-9 * max(abs(sim.model.q8_unloaded), 1e-3)
        # Python's damping at C's x0 (its own at its x0 is 2e-9 away: see the docstring)
        model = CraneModel(params)
        C_at_c = modal_damping.modal_damping_matrix(model, x0, NativeStepper(model).evaluate)[0]
        assert np.max(np.abs(C - C_at_c)) <= 1e-9 * np.max(np.abs(C_at_c))
        worst_C = max(worst_C, np.max(np.abs(C - sim.model.C_modal)) / np.max(np.abs(sim.model.C_modal)))
        sim.model.C_modal[...] = C       # the sub-step from the same damping as C's
        h_py, cause_py, growing = python_sub_step(sim.model, sim.x, sim._stepper)
        assert cause == cause_py == sim.sub_step_cause
        assert abs(h - h_py) <= (UNSTABLE_RTOL if growing else 1e-9) * h_py
    print(f"\nwhole start: C_modal from C's own x0 within {worst_C:.2e} of Python's largest entry")


def test_rk4_step_limit_matches_linearize(lib):
    rng = np.random.default_rng(3)
    lam = np.concatenate([rng.normal(size=300) + 1j * rng.normal(size=300) * 30,
                          -np.abs(rng.normal(size=50)), 1j * rng.normal(size=50),
                          10.0 ** rng.uniform(-3, 9, size=50) * np.exp(1j * rng.uniform(0, 2 * np.pi, size=50)),
                          [0.0, 1.0, -1.0, 2j, -2.0 + 0j]])
    ref = linearize.rk4_step_limits(lam)
    ours = np.array([lib.crane_rk4_step_limit(z.real, z.imag) for z in lam])
    assert np.array_equal(np.isinf(ours), np.isinf(ref))
    fin = np.isfinite(ref)
    dev = np.zeros(len(lam))
    dev[fin] = np.abs(ours[fin] - ref[fin]) / ref[fin]
    stable = lam.real <= 0
    assert np.max(dev[stable]) <= 1e-12
    # a growing mode crosses |R(z)| = |exp z| + 1e-12 where the two differ by
    # |z|^5/120 ~ 1e-12: the crossing moves by eps / (5 1e-12) ~ 4e-5 relative with the
    # last bit of either side, and numpy's own last bits depend on the CPU (its complex
    # square uses FMA where the CPU has it)
    assert np.max(dev[~stable]) <= UNSTABLE_RTOL


def test_sub_step_warning_text(lib, caplog):
    for params in (MODES["stiff"], MODES["overdamped_ground"], MODES["default"]):
        sim = CraneSimulator(params)
        sim.initialize()
        caplog.clear()
        with caplog.at_level("WARNING", logger="truck_crane.substep"):
            warned = substep.warn_if_tiny(sim.sub_step, sim.sub_step_cause, sim.model.par)
        msg = ctypes.create_string_buffer(512)
        with CStart(lib, params) as c:
            rc = lib.crane_sub_step_warning(c.s, sim.sub_step, sim.sub_step_cause.encode(), msg, 512)
        assert rc == int(warned)
        assert msg.value.decode() == (caplog.records[0].getMessage() if warned else "")
    with CStart(lib, {}) as c:           # a cause that is no parameter
        lib.crane_sub_step_warning(c.s, 1e-4, b"the mode of q9", msg, 512)
    assert msg.value.decode().startswith("the mode of q9 forces an RK4 sub-step of 0.1 ms (10000 ")


def test_entry_points_check_their_arguments(lib):
    msg = ctypes.create_string_buffer(256)
    z = np.zeros(40)
    assert lib.crane_initial_state(None, z.ctypes.data, z.ctypes.data, msg, 256) == 1
    assert msg.value.startswith(b"crane_initial_state")
    assert lib.crane_unloaded_q8(None, None, msg, 256) == 1
    assert lib.crane_modal_damping(None, z.ctypes.data, msg, 256) == 1
    h = ctypes.c_double()
    assert lib.crane_choose_sub_step(None, z.ctypes.data, ctypes.byref(h), msg, 16, msg, 256) == 1
    with CStart(lib, {}) as c:
        assert lib.crane_initial_state(c.s, None, z.ctypes.data, None, 0) == 1     # no message buffer
        assert lib.crane_choose_sub_step(c.s, z.ctypes.data, ctypes.byref(h), None, 0, msg, 256) == 1


DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "crane_build.h"
#include "crane_params_table.h"

/* the C start for the defaults with the overrides name=value of one argument group
 * (groups separated by "--"): as crane_sim_initialize runs it */
static int run(int argc, char **argv)
{
    double par[CRANE_NPAR], x[CRANE_NX], u[CRANE_NU], q8 = 0.0, h;
    char msg[512], cause[64], warn[512];
    crane_model_store *s;
    int i, rc;
    for (i = 0; i < CRANE_NPAR; i++)
        par[i] = crane_param_table()[i].value;
    for (i = 0; i < argc; i++) {
        char *eq = strchr(argv[i], '=');
        *eq = '\0';
        par[crane_param_index(argv[i])] = atof(eq + 1);
    }
    s = crane_model_new(par, msg, sizeof msg);
    if (s == NULL)
        return printf("new: %s\n@@\n", msg), 0;
    rc = crane_initial_state(s, x, u, msg, sizeof msg);
    if (rc == 0 && crane_unloaded_q8(s, &q8, msg, sizeof msg) == 0 && crane_modal_damping(s, x, msg, sizeof msg) == 0
        && crane_choose_sub_step(s, x, &h, cause, sizeof cause, msg, sizeof msg) == 0) {
        crane_sub_step_warning(s, h, cause, warn, sizeof warn);
        printf("ok %.17g %.17g %.17g %s\n@@\n", x[8], q8, h, cause);
    } else {
        printf("refused: %s\n@@\n", msg);     /* messages may hold newlines (scipy's) */
    }
    crane_model_free(s);
    return 0;
}

int main(int argc, char **argv)
{
    int start = 1, i;
    for (i = 1; i <= argc; i++)
        if (i == argc || strcmp(argv[i], "--") == 0) {
            run(i - start, argv + start);
            start = i + 1;
        }
    return 0;
}
"""


def test_valgrind_memcheck(build, lib, tmp_path):
    """A C driver through the whole start (statics with its fallback, lift cases 2 and 4
    with their helper models, damping, sub-step) under memcheck: no error, no leak; and
    its results are the library's."""
    valgrind = need_tool("valgrind", why="memcheck of the C start")
    cc, out, objs, _ = build
    src = tmp_path / "driver.c"
    src.write_text(DRIVER)
    exe = tmp_path / "driver"
    subprocess.run([cc, *STRICT, "-g", "-I", str(NATIVE), str(src), *map(str, objs), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    groups = [{}, {"load.lift_case": 2}, {"load.lift_case": 4, "hoist.mode": 0},
              {"support.mode": 1, "travel.mode": 1, "slew.mode": 1, "hoist.mode": 1}, MODES["near_tipping"],
              MODES["tipping"]]
    args = []
    for g in groups:
        args += [f"{k}={float(v)!r}" for k, v in g.items()] + ["--"]
    proc = subprocess.run([valgrind, "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=all",
                           "-q", str(exe), *args[:-1]], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.split("\n@@\n")[:-1]
    assert len(lines) == len(groups)
    for g, line in zip(groups, lines):
        with CStart(lib, g) as c:
            st = c.initial_state()
            if isinstance(st, str):
                assert line == f"refused: {st}"
                continue
            assert line.startswith("ok ")
            x8 = float(line.split()[1])
            assert x8 == st[0][8]


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
