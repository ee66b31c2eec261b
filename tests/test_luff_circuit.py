"""The luffing circuit on the crane (tests/luff_coupling.py: CraneSimulator and the
hydraulics model stepped as the SSP masters step the FMUs): the boom held after a line
break, the leakages at their range maximum, the pump's flow limit and power, and the
coupling step against stability for both masters (figures in docs/ssp.md)."""
import numpy as np
import pytest

from crane_fmi.tables.luff_hydraulics import TABLE
from luff_coupling import couple, pressures

VAPOUR_GAUGE = TABLE["oil.vapour_pressure"].start - TABLE["ambient.pressure"].start
RELIEF = TABLE["relief.pressure"].start


def broken_from(t_break):
    return lambda t: 1.0 if t >= t_break else 0.0


def lift_hold_lower(t):
    """Valve command: full opening up for 2.5 s, closed, then lowering at 0.6."""
    return 0.0 if t < 0.5 else 1.0 if t < 3.0 else 0.0 if t < 4.0 else -0.6 if t < 6.5 else 0.0


def test_the_boom_holds_after_a_line_break():
    """Both lines between valve and cylinder broken at t = 1 s, valve closed: the
    counterbalance valve holds the boom (it rises by 0.15 mrad: the rod side's 3 bar are
    gone); the broken lines are at ambient pressure."""
    run, _ = couple(10.0, 0.01, line_break=broken_from(1.0))
    assert run["failed"] == ""
    q12 = run["q12"]
    assert np.abs(q12 - q12[0]).max() < 1e-3
    assert abs(run["p_line"][-1]) < 0.5e5 and abs(run["p_b"][-1]) < 0.5e5
    assert np.all(run["cbv_opening"] == 0.0)


def test_without_counterbalance_function_the_line_break_drops_the_boom():
    """The same break with the bore side open to line A (the seat of the counterbalance
    valve as leaky as a hose): the boom falls."""
    run, _ = couple(5.0, 0.01, line_break=broken_from(1.0), hydraulics={"cbv_leakage": 1e-8})
    q12 = run["q12"][np.isfinite(run["q12"])]
    assert q12[0] - q12.min() > 0.1


def test_the_boom_holds_with_the_leakages_at_their_range_maximum():
    """Valve and counterbalance-seat leakage at the largest value their ranges allow,
    and both lines broken at t = 1 s: the boom sinks by less than 5 mrad in 10 s."""
    leaky = {"valve_leakage": TABLE["valve.leakage_conductance"].max,
             "cbv_leakage": TABLE["counterbalance.leakage_conductance"].max}
    for line_break in (lambda t: 0.0, broken_from(1.0)):
        run, _ = couple(10.0, 0.01, line_break=line_break, hydraulics=leaky)
        assert run["failed"] == ""
        assert np.abs(run["q12"] - run["q12"][0]).max() < 5e-3


def test_the_pump_limits_the_luffing_speed_and_reports_its_power():
    """Full valve opening up: the pump delivers its 100 L/min, the cylinder moves at that
    flow over the bore area, the pump's power is its pressure times its delivery."""
    run, model = couple(3.0, 0.01, command=lambda t: 1.0)
    late = run["time"] > 1.5
    q_max = model.p.pump_max_flow
    assert run["pump_flow"].max() == pytest.approx(q_max)
    assert np.all(run["pump_flow"] <= q_max)
    assert run["velocity"][late].mean() == pytest.approx(q_max / model.p.area_a, rel=0.05)
    assert np.allclose(run["pump_power"], run["p_pump"] * run["pump_flow"])
    load_power = run["force"][late] * run["velocity"][late]
    assert np.all(load_power < run["pump_power"][late])


@pytest.fixture(scope="module")
def reference():
    """Lift, hold and lower at a 2 ms step (Jacobi)."""
    run, _ = couple(8.0, 0.002, command=lift_hold_lower)
    assert run["failed"] == ""
    return run


@pytest.mark.parametrize("master", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("step", [0.005, 0.01, 0.02])
def test_the_coupling_is_stable_and_physical_for_both_masters(reference, master, step):
    """Every pressure between vapour pressure and relief setting, the luff angle within
    2 mrad of the 2 ms run (against 1 ms: at most 0.6 mrad at 10 ms, 1.0 mrad at 20 ms), and the
    hydraulics' piston where the crane's cylinder is (its volumes follow the length)."""
    run, model = couple(8.0, step, master=master, command=lift_hold_lower)
    assert run["failed"] == ""
    p = pressures(run)
    assert np.all((p > VAPOUR_GAUGE) & (p < RELIEF))
    q12 = np.interp(reference["time"], run["time"], run["q12"])
    assert np.abs(q12 - reference["q12"]).max() < 2e-3
    crane_piston = np.clip(run["length"] - model.p.retracted_length, 0.0, model.p.stroke)
    # Jacobi: the crane's length extrapolated over the step, off by at most a step's velocity
    # change times the step, not more at the end than anywhere (no drift); Gauss-Seidel's
    # length input is the step's end: the same to the last bits, one step ahead
    lead = 0.0 if master == "jacobi" else 1.0
    offset = np.abs(run["piston"][1:] - crane_piston[1:] - lead * run["velocity"][1:] * step)
    assert offset.max() <= np.abs(np.diff(run["velocity"])).max() * step + 1e-12
    assert offset[-1] < 1e-5


def test_the_plain_force_coupling_is_unstable_at_10_ms():
    """Without the crane's damper and its compensation (coupling.impedance = 0): the oil
    column against the boom makes the explicit master diverge."""
    run, _ = couple(3.0, 0.01, crane={"luff.cylinder_damping": 0.0}, hydraulics={"coupling_impedance": 0.0},
                    command=lift_hold_lower)
    p = pressures(run)
    assert run["failed"] or p.max() > RELIEF
