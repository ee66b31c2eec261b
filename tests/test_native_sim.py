"""The C simulator (crane_sim.c, the standalone FMU's model) against the Python
CraneSimulator: the same start, steps, outputs, messages and states."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from crane_cosim.scenario_files import load_scenario
from truck_crane.signals import INPUT_INDEX, INPUTS, OUTPUTS
from truck_crane.simulator import CraneSimulator, SimulationError

from native_objects import native_library
from native_sim_lib import CSim

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.toml"))


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return native_library(tmp_path_factory.getbasetemp()).lib     # tests/native_objects.py


#: components of one physical vector share its scale (a planar lift's out-of-plane
#: sway q[10] is round-off beside q[9]: 1e-6 rad of cab asymmetry)
_VECTORS = [[f"q[{i}]" for i in c] for c in ((7, 8), (9, 10), (16, 17))]
_VECTORS += [[f"qd[{i}]" for i in c] for c in ((7, 8), (9, 10), (16, 17))]
_VECTORS += [[f"{p}.{a}" for a in "xyz"] for p in ("load", "boom.tip")]
_VECTORS += [["boom.deflection_vertical", "boom.deflection_horizontal"],
             [f"S{i}.force" for i in range(4)], [f"S{i}.pressure" for i in range(4)]]
_INDEX = {s.name: i for i, s in enumerate(OUTPUTS)}


def scales(rows: np.ndarray) -> np.ndarray:
    """Each signal's scale over a run: the largest magnitude of the quantity it is a
    component of (its own where it is a scalar; 1 where it stays 0)."""
    s = np.abs(rows).max(axis=0)
    for names in _VECTORS:
        idx = [_INDEX[n] for n in names]
        s[idx] = s[idx].max()
    return np.where(s > 0, s, 1.0)


def run_both(lib, scenario, duration=None):
    """Python and C runs of a scenario on its output grid: (rows_py, rows_c, messages)."""
    h = scenario.output_interval
    n = int(round((duration or scenario.duration) / h))
    py = CraneSimulator(scenario.parameters)
    py.initialize(0.0)
    c = CSim(lib, scenario.parameters)
    assert c.error == ""
    assert c.initialize(0.0) == ""
    profiles = [(INPUT_INDEX[k], p if callable(p) else (lambda t, v=float(p): v))
                for k, p in scenario.commands.items()]
    rows_py, rows_c = [py.outputs()], [c.outputs()[0]]
    u = py.inputs.copy()
    msgs = []
    for k in range(n):
        for i, prof in profiles:
            u[i] = prof(k * h)
        py.set_inputs(u)
        c.set_inputs(u)
        try:
            py.step(h)
            e_py = ""
        except SimulationError as exc:
            e_py = str(exc)
        e_c = c.step(h)
        msgs.append((e_py, e_c))
        if e_py or e_c:
            break
        rows_py.append(py.outputs())
        rows_c.append(c.outputs()[0])
    c.close()
    return np.array(rows_py), np.array(rows_c), msgs


def test_input_names_are_the_signals(lib):
    import ctypes
    f = ctypes.CDLL(str(lib)).crane_sim_input_name
    f.restype = ctypes.c_char_p
    assert [f(i).decode() for i in range(len(INPUTS))] == [s.name for s in INPUTS]
    assert f(-1) == b"" and f(len(INPUTS)) == b""


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenarios_agree(lib, path):
    scenario = load_scenario(path)
    rows_py, rows_c, msgs = run_both(lib, scenario, duration=scenario.duration)
    assert all(a == b for a, b in msgs), msgs[-1]
    dev = np.abs(rows_c - rows_py) / scales(rows_py)
    worst = np.unravel_index(np.argmax(dev), dev.shape)
    assert dev.max() <= 1e-9, (f"{OUTPUTS[worst[1]].name} at row {worst[0]}: "
                               f"{rows_c[worst]} vs {rows_py[worst]} (relative {dev.max():.3g})")
