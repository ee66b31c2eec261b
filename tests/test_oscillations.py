"""Small oscillations against closed forms: pendulum, boom bending, rigid body on supports."""
import numpy as np
import pytest
import scipy.linalg

from reference_kinematics import ReferenceCrane
from test_derivation import mass_matrix_from_T
from truck_crane.linearize import dominant_mode, natural_modes
from truck_crane.model import GAP_MID
from truck_crane.simulator import CraneSimulator

RIGID_CRANE = {"chassis.front_beam_EI": 1e13, "chassis.rear_beam_EI": 1e13, "chassis.long_beam_EI": 1e13,
               "chassis.torsion_stiffness": 1e12, "bearing.stiffness": 1e12,
               "ground.stiffness": 1e10, "outrigger.stiffness": 1e11, "hoist.mode": 0}


def static(params):
    sim = CraneSimulator(params)
    sim.initialize()
    return sim


def test_pendulum_period_from_simulation():
    """Swing the load of a stiff crane and time the zero crossings: T = 2 pi sqrt(l/g)."""
    # stiff boom and bearing, no structural damping (whose stiff modes would force tiny steps)
    stiff = {"bearing.stiffness": 1e10, "boom.EI_vertical": 1e10, "boom.EI_horizontal": 1e10,
             "boom.damping_beta": 0.0, "bearing.damping_beta": 0.0}
    sim = static(stiff)
    l, g = sim.x[13], sim.model.par["environment.gravity"]
    sim.x[9] = 0.02
    sim._out = None
    t, q9 = [], []
    for _ in range(1500):                       # 15 s, three periods
        sim.step(0.01)
        t.append(sim.t)
        q9.append(sim.x[9])
    q9 = np.array(q9)
    i = np.flatnonzero((q9[:-1] < 0) & (q9[1:] >= 0))
    tc = np.array(t)[i] - q9[i] * 0.01 / (q9[i + 1] - q9[i])      # interpolated up-crossings
    period = np.mean(np.diff(tc))
    assert abs(period / (2 * np.pi * np.sqrt(l / g)) - 1) < 0.01


def boom_modal_mass(v, L, q12, load_vertical):
    """Single-mode boom mass for v(z) = q z^2 / L: sum m_i (z_i^2/L)^2 + tip masses L^2."""
    L0, ls = v["boom.length_min"], v["boom.section_length"]
    e = L - L0
    gauss = [(-np.sqrt(0.6), 5 / 9), (0.0, 8 / 9), (np.sqrt(0.6), 5 / 9)]
    m = 0.0
    for ms, a, b in [(v["boom.base_mass"], 0, L0), (v["boom.middle_mass"], L0 - GAP_MID - ls + e / 2, L0 - GAP_MID + e / 2),
                     (v["boom.fly_mass"], L0 - ls + e, L)]:
        c, h = (a + b) / 2, (b - a) / 2
        m += sum(ms * w / 2 * ((c + x * h) ** 2 / L) ** 2 for x, w in gauss)
    m += v["boom.head_mass"] * L * L
    # rigid rope: the hook load follows the tip vertically, not horizontally (it swings)
    m += load_vertical * (v["load.mass"] + v["load.hook_mass"]) * (L * np.cos(q12)) ** 2
    return m


@pytest.mark.parametrize("coordinate, ei, vertical", [(8, "boom.EI_vertical", 1), (7, "boom.EI_horizontal", 0)])
def test_boom_bending_modes_match_single_mode_closed_form(coordinate, ei, vertical):
    sim = static(RIGID_CRANE)
    v, L, q12 = sim.model.par, sim.x[15], sim.x[12]
    w_closed = np.sqrt(4 * v[ei] / L / boom_modal_mass(v, L, q12, vertical))
    w_model = dominant_mode(sim.model, sim.x, coordinate)
    assert abs(w_model / w_closed - 1) < 0.02, (w_model, w_closed)


def test_support_modes_match_rigid_body_on_four_springs():
    """Rigid chassis and upper on the four support springs: heave, roll and pitch from a
    3-DOF plate model built on the independent reference kinematics."""
    # no load: a hanging load swings instead of following the plate's tilt
    params = dict(RIGID_CRANE, **{"boom.EI_vertical": 1e12, "boom.EI_horizontal": 1e12,
                                  "load.mass": 0.0, "load.hook_mass": 1.0})
    params.pop("ground.stiffness"), params.pop("outrigger.stiffness")
    sim = static(params)
    model, v = sim.model, sim.model.par
    ref = ReferenceCrane(v)
    xs = np.array([ref.xF, ref.xF, ref.xR, ref.xR])
    ys = np.array([ref.b, -ref.b, ref.b, -ref.b])
    # plate coordinates (w, roll, pitch) -> support compressions q0..q3
    A = -np.column_stack([np.ones(4), ys, -xs])
    Tm = np.zeros((18, 3))
    Tm[:4] = A
    q0 = sim.x[:18]
    M3 = Tm.T @ mass_matrix_from_T(ref, q0) @ Tm
    K3 = model.k_sup * A.T @ A
    h = 1e-6
    for i in range(3):          # gravity's (geometric) share of the stiffness
        for j in range(3):
            ei, ej = Tm[:, i] * h, Tm[:, j] * h
            K3[i, j] += (ref.potential(q0 + ei + ej) - ref.potential(q0 + ei - ej)
                         - ref.potential(q0 - ei + ej) + ref.potential(q0 - ei - ej)) / (4 * h * h) \
                - (32 * 0)   # elastic terms vanish for a rigid plate (q4..q6 = 0, no torsion)
    w3 = np.sqrt(scipy.linalg.eigvalsh(K3, M3))
    w_model, _, coords = natural_modes(model, sim.x)
    support_like = [dominant_mode(model, sim.x, c) for c in range(4)]
    for w in w3:
        nearest = w_model[np.argmin(np.abs(w_model - w))]
        assert abs(nearest / w - 1) < 0.02, (w3, w_model[:12], support_like)
