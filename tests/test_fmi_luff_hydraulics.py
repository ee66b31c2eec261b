"""LuffHydraulics FMU: builds, validates, holds the load (also with both lines broken),
opens in the right direction."""
import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from crane_fmi.tables.luff_hydraulics import TABLE

OUTPUTS = ["cylinder.force", "chamber.pressure_a", "chamber.pressure_b", "line.pressure_a", "valve.flow",
           "valve.spool", "pump.flow", "pump.power", "counterbalance.opening"]


@pytest.fixture(scope="module")
def fmu(project_build):
    return str(project_build / "LuffHydraulics.fmu")      # the session's build (tests/project_build.py)


def run(fmu, step, stop, **start):
    return simulate_fmu(fmu, stop_time=stop, output_interval=step, start_values=start, output=OUTPUTS)


def test_validates_with_no_problems(fmu):
    assert validate_fmu(fmu) == []


@pytest.mark.parametrize("step", [1e-4, 1e-2, 0.1])
def test_closed_valve_holds_the_initial_force(fmu, step):
    stop = 0.05 if step == 1e-4 else 5.0
    r = run(fmu, step, stop, **{"cylinder.initial_force": 1.5e5, "cylinder.position": 5.0})
    assert np.allclose(r["cylinder.force"], 1.5e5, rtol=1e-3)
    supply = TABLE["pump.pressure_setting"].start
    for chamber in ("chamber.pressure_a", "chamber.pressure_b", "line.pressure_a"):
        assert np.all((r[chamber] >= 0.0) & (r[chamber] <= supply))
    assert np.all(np.abs(r["valve.flow"]) < 1e-6)
    assert np.all(r["counterbalance.opening"] == 0.0)
    assert np.all(r["pump.flow"] < 0.01 * TABLE["pump.max_flow"].start)     # standby: leakage only


def test_closed_valve_holds_with_both_lines_broken(fmu):
    r = run(fmu, 1e-2, 3.0, **{"cylinder.initial_force": 1.5e5, "cylinder.position": 5.0, "fault.line_break": 1.0})
    assert abs(r["line.pressure_a"][-1]) < 0.5e5 and abs(r["chamber.pressure_b"][-1]) < 0.5e5
    assert np.all(r["counterbalance.opening"] == 0.0)
    bore_force = r["chamber.pressure_a"] * TABLE["cylinder.bore_diameter"].start ** 2 * np.pi / 4
    assert np.allclose(bore_force, bore_force[0], rtol=1e-3)


@pytest.mark.parametrize("command, sign", [(0.6, 1.0), (-0.6, -1.0)])
def test_open_valve_flows_and_pressurizes_the_right_chamber(fmu, command, sign):
    # position fixed, cylinder extending/retracting at 2 cm/s in the commanded direction
    r = run(fmu, 1e-3, 1.0, **{"valve.command": command, "cylinder.velocity": 0.02 * sign,
                               "cylinder.initial_force": 1e5})
    early = int(0.05 / 1e-3)
    assert np.sign(r["valve.flow"][early:]).tolist() == [sign] * (len(r) - early)
    fed, drained = ("chamber.pressure_a", "chamber.pressure_b") if sign > 0 else \
        ("chamber.pressure_b", "chamber.pressure_a")
    assert r[fed][-1] > r[fed][0] + 1e6
    assert r[drained][-1] < 0.1 * TABLE["pump.pressure_setting"].start  # only the orifice back-pressure
    assert sign * (r["cylinder.force"][-1] - r["cylinder.force"][0]) > 0.0
    assert r["valve.spool"][-1] == pytest.approx(command, rel=1e-3)
