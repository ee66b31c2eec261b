"""The native communication step (native_src/crane_step.c) against the Python model.

``NativeStepper.rhs`` must reproduce ``CraneModel.evaluate`` and ``NativeStepper.step``
the RK4 loop of ``CraneSimulator.step``, in every mode the scenarios use. The
trajectory check runs both side by side over the paper's three lift-off cases
(Table 1: 3 t at slew 0, hoist 0.25 m/s from t = 0.5 s).

Relative difference of a state component: its largest deviation over the run divided
by the largest magnitude it reaches (floor 1e-12, for components that stay at zero).
"""
from __future__ import annotations

import numpy as np
import pytest

from truck_crane.model import N_X, CraneModel
from truck_crane.native import NativeStepper
from truck_crane.signals import INPUT_INDEX
from truck_crane.simulator import CraneSimulator
from truck_crane.statics import initial_state

RTOL_RHS = 1e-10
RTOL_TRAJ = 1e-9
HOIST = INPUT_INDEX["hoist.speed_cmd"]

MODES = {
    "case1_elastic": {"load.lift_case": 1},
    "case2_elastic": {"load.lift_case": 2},
    "case3_elastic": {"load.lift_case": 3},
    "case2_force_hoist": {"load.lift_case": 2, "hoist.mode": 1},
    "rigid_rope": {"hoist.mode": 0},
    "force_drives": {"slew.mode": 1, "luff.mode": 1, "telescope.mode": 1},
    "tyres_force_travel": {"support.mode": 1, "travel.mode": 1},
    "tyres_kinematic_travel": {"support.mode": 1, "travel.mode": 0},
}


def perturbed_inputs(rng):
    u = rng.normal(size=14)
    u[[1, 3, 4, 6, 8, 11, 12]] *= [2e4, 1e5, 1e4, 3e4, 1e3, 1e3, 1e3]
    u[[0, 2, 5, 7, 9, 10]] *= 0.2
    u[13] = 15.0 * rng.normal()
    return u


def rel_err(a, b, floor):
    return np.max(np.abs(a - b) / np.maximum(np.abs(b), floor))


BLOCKS = [slice(0, 18), slice(18, 36), slice(36, 38), slice(38, 39), slice(39, 40)]


def rhs_err(a, b):
    """Largest deviation in each block of x' (rates, accelerations, winch, powers) over
    the block's magnitude, with floors 0.1 m/s, 0.1 m/s2 and 100 W (the powers are sums
    of terms of 1e3 W - forces of 1e4-1e5 N at cm/s - that cancel)."""
    floors = [0.1, 0.1, 0.1, 100.0, 100.0]
    return max(np.max(np.abs(a[s] - b[s])) / max(np.max(np.abs(b[s])), f) for s, f in zip(BLOCKS, floors))


def start_state(model, grounded: bool) -> np.ndarray:
    """A plausible state without solving the statics: drives at their start values,
    supports compressed by a quarter of the weight, the rope 1 cm stretched and, if
    ``grounded``, the load pressed 1 mm into the ground."""
    x = np.zeros(N_X)
    q = model.start_coordinates()
    q[:4] = model.weight / (4 * model.k_sup)
    if grounded:
        r, _, _ = model.eom.generators(q, np.zeros(18), model.p)
        q[13] = r[13, 2] - model.ground_contact_z + 1e-3
    x[:18] = q
    x[36] = q[13] + (model.lead_length(q) - model.lead_ref) / model.falls - 0.01
    return x


@pytest.mark.parametrize("name", sorted(MODES))
def test_rhs_matches_python(name):
    model = CraneModel(MODES[name], backend="python")
    st = NativeStepper(model)
    x0 = start_state(model, grounded=MODES[name].get("load.lift_case", 1) > 1)
    rng = np.random.default_rng(7)
    scale = np.r_[np.full(18, 1e-3), np.full(18, 1e-2), 1e-3, 1e-2, 0.0, 0.0]
    for k in range(8):
        x = x0 + rng.normal(size=N_X) * scale * (k > 0)
        u = perturbed_inputs(rng) * (k > 1)
        a, b = st.rhs(x, u), model.evaluate(x, u)
        assert rhs_err(a, b) < RTOL_RHS, k


END_STOPS = [  # (coordinate index in x, parameter of its limit, input, command towards it)
    (12, "boom.angle_max", "luff.speed_cmd", 0.1), (12, "boom.angle_min", "luff.speed_cmd", -0.1),
    (15, "boom.length_max", "telescope.speed_cmd", 0.5), (15, "boom.length_min", "telescope.speed_cmd", -0.5),
    (36, None, "hoist.speed_cmd", 0.25)]


@pytest.mark.parametrize("i, limit, name, cmd", END_STOPS)
def test_rhs_matches_python_near_end_stops(i, limit, name, cmd):
    """The followers' braking curves and end-stop flags, approached at speed."""
    model = CraneModel(backend="python")
    st = NativeStepper(model)
    x0 = start_state(model, grounded=False)
    lim = model.par[limit] if limit else 0.5          # ROPE_MIN for the winch (l_u)
    u = np.zeros(14)
    u[INPUT_INDEX[name]] = cmd
    for gap in (0.2, 0.05, 0.01, 2e-3, 5e-4, 0.0, -1e-3):
        x = x0.copy()
        towards = np.sign(cmd) if i != 36 else -1.0       # hauling in shortens l_u
        x[i] = lim - towards * gap
        if i == 36:
            x[37] = 0.2                                   # winch speed hauling in
        else:
            x[18 + i] = 0.8 * cmd
        (a, da), (b, db) = st.evaluate(x, u, True), model.evaluate(x, u, diagnostics=True)
        assert rhs_err(a, b) < RTOL_RHS, gap
        assert da["at_stop"] == db["at_stop"], gap


@pytest.mark.parametrize("name", sorted(MODES))
def test_diagnostics_match_python(name):
    model = CraneModel(MODES[name], backend="python")
    st = NativeStepper(model)
    x0 = start_state(model, grounded=MODES[name].get("load.lift_case", 1) > 1)
    rng = np.random.default_rng(11)
    for k in range(4):
        x = x0 + rng.normal(size=N_X) * np.r_[np.full(18, 1e-3), np.full(18, 1e-2), 1e-3, 1e-2, 0, 0] * (k > 0)
        u = perturbed_inputs(rng) * (k > 1)
        _, a = st.evaluate(x, u, diagnostics=True)
        _, b = model.evaluate(x, u, diagnostics=True)
        assert a.keys() == b.keys()
        for key in b:
            if isinstance(b[key], (bool, np.bool_)):
                assert a[key] == b[key], key
            else:
                scale = max(float(np.max(np.abs(b[key]))), 1.0)
                assert np.max(np.abs(np.asarray(a[key]) - b[key])) <= 1e-10 * scale, key


def test_step_matches_simulator_step_from_one_state():
    sim = CraneSimulator({"load.lift_case": 2}, backend="python")
    sim.initialize()
    st = NativeStepper(sim.model)
    sim.set_input("hoist.speed_cmd", 0.25)
    for h in (0.01, 0.0013, 0.002, 0.005):
        x0 = sim.x.copy()
        x_native = st.step(x0, sim.inputs, h, sub_step(sim))
        sim.step(h)
        floor = np.r_[np.full(18, 1e-3), np.full(18, 1e-2), np.full(4, 1.0)]
        assert rel_err(x_native, sim.x, floor) < 1e-11, h


def test_step_does_not_touch_its_arguments():
    model = CraneModel(backend="python")
    st = NativeStepper(model)
    x, u = initial_state(model)
    x_keep, u_keep = x.copy(), u.copy()
    x1 = st.step(x, u, 0.01)
    assert x1 is not x
    np.testing.assert_array_equal(x, x_keep)
    np.testing.assert_array_equal(u, u_keep)


def test_singular_mass_matrix_gives_nan_not_a_crash():
    model = CraneModel(backend="python")
    st = NativeStepper(model)
    x, u = initial_state(model)
    st._arrays["M_chassis"][:] = 0.0
    st._arrays["W"][:] = 0.0          # massless crane (the stepper's own copy): M_ff singular
    assert np.all(np.isnan(st.step(x, u, 0.01)))


# The comparison needs a well-conditioned model: the native step takes the simulator's
# stability-bounded sub_step. (With the former load-ground friction scale of 1e-3 m/s
# at 2 ms sub-steps, c dt / m = 9.8 lay outside RK4's stability interval of 2.8: the
# grounded load's creep chattered and a 1e-15 perturbation of x0 grew to ~2 % in qd10
# within 5 s in Python alone, so no two implementations could agree to 1e-9 there.)
TABLE1 = [(1, {}), (2, {}), (3, {})]


def sub_step(sim):
    return getattr(sim, "sub_step", None)


@pytest.mark.slow
@pytest.mark.parametrize("case, extra", TABLE1, ids=["case1", "case2", "case3"])
def test_table1_trajectory_matches_python(case, extra):
    params = {"load.lift_case": case, "load.mass": 3000.0, "slew.angle_start": 0.0, **extra}
    sim = CraneSimulator(params, backend="python")
    sim.initialize()
    st = NativeStepper(sim.model)
    h, n = 0.01, 500
    x = sim.x.copy()
    ref, nat = [sim.x.copy()], [x.copy()]
    for k in range(n):
        sim.set_input("hoist.speed_cmd", 0.25 if k * h >= 0.5 - 1e-12 else 0.0)
        x = st.step(x, sim.inputs, h, sub_step(sim))
        sim.step(h)
        ref.append(sim.x.copy())
        nat.append(x.copy())
    ref, nat = np.array(ref), np.array(nat)
    scale = np.maximum(np.max(np.abs(ref), axis=0), 1e-12)
    err = np.max(np.abs(nat - ref), axis=0) / scale
    assert np.max(err) < RTOL_TRAJ, (int(np.argmax(err)), float(np.max(err)))


@pytest.mark.parametrize("mode", ["case1_elastic", "tyres_force_travel", "rigid_rope"])
def test_frame_mass_assembly_equals_the_generic_sum(mode):
    """crane_step.c assembles M and h through the upper frame (rigid-body form); the
    Python model sums W_ab J_a^T J_b over all generators. Same matrices to rounding."""
    model = CraneModel(MODES[mode], backend="native")
    stepper = NativeStepper(model)
    x0, _ = initial_state(model)
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = x0.copy()
        x[:18] += 0.02 * rng.normal(size=18)
        x[18:36] = 0.3 * rng.normal(size=18)
        x[12], x[15] = 0.3 + rng.random(), 9.0 + 6.0 * rng.random()
        u = perturbed_inputs(rng)
        _, d_c = stepper.evaluate(x, u, diagnostics=True)
        _, d_p = model.evaluate(x, u, diagnostics=True)
        assert np.max(np.abs(d_c["M"] - d_p["M"])) < 1e-13 * np.max(np.abs(d_p["M"]))
        assert np.array_equal(d_c["M"], d_c["M"].T)
        assert np.max(np.abs(d_c["h"] - d_p["h"])) < 1e-13 * np.max(np.abs(d_p["h"]))


def test_stepper_refuses_a_generator_layout_it_was_not_written_for():
    model = CraneModel({}, backend="native")
    model.W = model.W.copy()
    model.W[5, 6] = model.W[6, 5] = 1.0          # couple two boom points
    with pytest.raises(OSError, match="rigid upper block"):
        NativeStepper(model)
    assert CraneSimulator()._stepper is not None


def test_first_stage_reuse_is_exact_and_used_when_state_and_inputs_repeat():
    """advance() takes the outputs' evaluation at the new state as the next step's first
    RK4 stage when x and u are bit-identical: same trajectory as plain RK4 steps, one
    evaluation fewer per step; a changed input or a restored state is not reused."""
    params = MODES["case1_elastic"]
    sim, ref = CraneSimulator(params), CraneSimulator(params)
    sim.initialize()
    ref.initialize()
    stepper = ref._stepper
    x, u = ref.x.copy(), ref.inputs.copy()
    reused = []
    for k in range(120):
        if k == 40:
            sim.set_input("hoist.speed_cmd", 0.25)
            u[HOIST] = 0.25
        if k == 80:                                  # restore an earlier state
            state = sim.get_state()
            sim.set_state(state)
            sim.x = sim.x.copy()
            sim.x[18 + 9] += 1e-3
            x = sim.x.copy()
        sim.step(0.01)
        reused.append(sim._stepper.info.reused)
        x = stepper.step(x, u, 0.01, sim.sub_step)
        assert np.array_equal(sim.x, x), k
    assert reused[0] == 0 and reused[40] == 0 and reused[80] == 0
    assert sum(reused) == 117


def test_python_path_reuses_the_outputs_evaluation_exactly():
    """The Python path takes the outputs' evaluation as the next first RK4 stage too:
    same bits as plain RK4 on CraneModel.evaluate."""
    sim = CraneSimulator(MODES["case1_elastic"], backend="python")
    sim.initialize()
    model, x, u = sim.model, sim.x.copy(), sim.inputs.copy()
    calls = []
    evaluate = model.evaluate

    def counted(*args, **kw):
        calls.append(1)
        return evaluate(*args, **kw)
    model.evaluate = counted
    for k in range(12):
        if k == 5:
            sim.set_input("hoist.speed_cmd", 0.25)
            u[HOIST] = 0.25
        sim.step(0.01)
        sim.outputs(copy=False)
        n = max(1, int(np.ceil(0.01 / sim.sub_step - 1e-9)))
        dt = 0.01 / n
        for _ in range(n):
            k1 = evaluate(x, u)
            k2 = evaluate(x + 0.5 * dt * k1, u)
            k3 = evaluate(x + 0.5 * dt * k2, u)
            k4 = evaluate(x + dt * k3, u)
            x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        assert np.array_equal(sim.x, x), k
    # 12 steps of n sub-steps (4 evaluations each) and 12 output evaluations, minus the
    # reused first stages (all but step 0 and the step after the input change)
    assert len(calls) == 12 * (4 * n + 1) - 10
