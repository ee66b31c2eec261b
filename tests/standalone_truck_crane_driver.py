"""Drive the TruckCrane FMU (either flavour) through fmpy's FMU2Slave, in this process.

Run by tests/test_standalone_truck_crane_*.py in subprocesses, so that a crash fails
the test. The host is tests/standalone_driver.py's (raw FMI statuses, every call's log
lines); its suites run unchanged where they fit the crane::

    python standalone_truck_crane_driver.py cases FMU CASES.json OUT.npz
    python standalone_truck_crane_driver.py parameters FMU     # standalone_driver's
    python standalone_truck_crane_driver.py lifecycle FMU      # standalone_driver's
    python standalone_truck_crane_driver.py states FMU OTHER_FLAVOUR_FMU OTHER_MODEL_FMU

``cases`` prints one JSON record per case (every call: function, status, log lines) and
writes each case's outputs, one row after initialization and after every step, in
truck_crane.signals.OUTPUTS order (NaN where a get failed), to OUT.npz as case<i>.
"""
from __future__ import annotations

import ctypes
import json
import os
import shutil
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "fmu_src"))

import standalone_driver as helper  # noqa: E402
from standalone_driver import Host, emit  # noqa: E402


def _output_order(host):
    """Index into read_outputs() (Reals, then Booleans) of each signals.OUTPUTS entry."""
    from truck_crane.signals import OUTPUTS
    position = {n: i for i, n in enumerate(host.output_names)}
    return np.array([position[s.name] for s in OUTPUTS])


def cases_suite(fmu, path, out_path):
    with open(path) as f:
        cases = json.load(f)
    host = Host(fmu, "equivalence")
    order = _output_order(host)
    arrays = {}

    def row():
        values = host.read_outputs()
        return np.full(len(order), np.nan) if values is None else np.asarray(values, dtype=float)[order]

    for k, case in enumerate(cases):
        host.reset()
        t = case.get("start", 0.0)
        status = host.start(case.get("parameters", {}).items(), t)
        rows = [row()]
        if "perturb_start" in case and status <= 1:
            perturb_start(host, case["perturb_start"])
        for h, inputs in case["steps"]:
            if inputs:
                host.set_values(inputs)
            host.step(t, h)
            t += h
            rows.append(row())
        host.raw("fmi2Terminate")
        arrays[f"case{k}"] = np.array(rows)
        emit(host.record(case["name"]))
    np.savez(out_path, **arrays)
    host.slave.freeInstance()


def perturb_start(host, seed, n_q=18, n_x=40, n_u=14):
    """Move the crane's static start positions by -2 .. 2 units in their last place (the
    size of the difference between two solutions of the statics) through an FMU state,
    with the modal damping's reference configuration: a twin of the run that shows how
    far round-off in the start carries (tests/test_standalone_truck_crane_equivalence.py)."""
    from crane_fmi import fmu_state
    handle = ctypes.c_void_p()
    host.raw("fmi2GetFMUstate", ctypes.byref(handle))
    blob = helper._state_bytes(host, handle)
    host.raw("fmi2FreeFMUstate", ctypes.byref(handle))
    identity = blob[12:28]
    state = fmu_state.decode(blob, identity, len(host.md.modelVariables))
    model = state.model.copy()
    q = model[3:3 + n_q]
    ref = model[3 + n_x + n_u:3 + n_x + n_u + n_q]
    assert np.array_equal(q, ref), "the start is the damping's reference configuration"
    moved = q + np.random.default_rng(seed).integers(-2, 3, n_q) * np.spacing(q)
    model[3:3 + n_q] = model[3 + n_x + n_u:3 + n_x + n_u + n_q] = moved
    status, handle = helper._deserialize(host, fmu_state.encode(identity, state._replace(model=model)))
    assert status == 0 and host.raw("fmi2SetFMUstate", handle) == 0, host.calls[-2:]
    host.raw("fmi2FreeFMUstate", ctypes.byref(handle))


def _state_of(fmu, name):
    """The serialized state of a freshly initialized instance of another FMU."""
    other = Host(fmu, name)
    other.start()
    handle = ctypes.c_void_p()
    other.raw("fmi2GetFMUstate", ctypes.byref(handle))
    return helper._state_bytes(other, handle)


def crafted(fmu, other_model_fmu):
    """standalone_driver's crafted records, a parameter out of its range, a sub-step
    that would make one step run for ever (as tests/hostile_driver.py) and the state
    of another model (another GUID)."""
    from crane_fmi import fmu_state
    from fmpy import read_model_description
    md = read_model_description(fmu)
    first = next(i for i, v in enumerate(md.modelVariables) if v.causality == "parameter" and v.type == "Real")
    foreign_model = _state_of(other_model_fmu, "other_model")

    def make(blob, n_values):
        out = helper.crafted_states(blob, n_values)
        out["crafted_parameter_out_of_range"] = helper.crafted_parameter(
            blob, n_values, first, float(md.modelVariables[first].max) * 2 + 1)
        identity = blob[12:28]
        good = fmu_state.decode(blob, identity, n_values)
        model = good.model.copy()
        model[2] = 1e-300
        out["crafted_sub_step"] = fmu_state.encode(identity, good._replace(model=model))
        out["other_model"] = foreign_model
        return out
    return make


def parameter_consistency(fmu, name="load.mass", value=1000.0, h=0.01):
    """A state taken with ``name`` = ``value`` restored into an instance initialized with
    the default: the continuation must be the original one, bit for bit."""
    host = Host(fmu, "consistency")
    host.start([(name, value)])
    for k in range(5):
        host.step(k * h, h)
    handle = ctypes.c_void_p()
    host.raw("fmi2GetFMUstate", ctypes.byref(handle))
    blob = helper._state_bytes(host, handle)
    host.step(5 * h, h)
    reference = host.read_outputs()
    host.reset()
    host.start()
    for k in range(3):
        host.step(k * h, h)
    host.calls = []
    status, restored = helper._deserialize(host, blob)
    host.raw("fmi2SetFMUstate", restored)
    host.step(5 * h, h)
    same = host.read_outputs() == reference
    _, read_back = host.get_vr("Real", [host.var[name].valueReference])
    emit(host.record(f"state:other_{name}", same=same, read_back=read_back[0], value=value))


def main(argv):
    suite, fmu = argv[0], argv[1]
    if suite == "cases":
        cases_suite(fmu, argv[2], argv[3])
    elif suite == "parameters":
        helper.parameters_suite(fmu)
    elif suite == "lifecycle":
        helper.lifecycle_suite(fmu)
    elif suite == "states":
        helper.states_suite(fmu, argv[2], crafted(fmu, argv[3]))
        parameter_consistency(fmu)
    else:
        raise SystemExit(f"unknown suite {suite}")
    emit({"case": "end"})


if __name__ == "__main__":
    main(sys.argv[1:])
    sys.stdout.flush()
    # pythonfmu's library aborts now and then when a process that loaded it shuts down
    # (tests/standalone_driver.py): every case ran (the "end" record), skip the shutdown,
    # and with it the atexit removal of the extractions: removed here
    if helper._EXTRACTED:
        shutil.rmtree(helper._EXTRACTED, ignore_errors=True)
    os._exit(0)
