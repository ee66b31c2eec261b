"""Drive a helper FMU (either flavour) through fmpy's FMU2Slave, in this process.

Run by the tests/test_standalone_*.py files in subprocesses, so that a crash fails the
test instead of the session. Usage::

    python standalone_driver.py cases FMU CASES.json     # the cases of a JSON list
    python standalone_driver.py parameters FMU           # every parameter at and beyond its range
    python standalone_driver.py lifecycle FMU            # calls out of order, of the wrong kind
    python standalone_driver.py states FMU OTHER_FMU     # serialized states, good and bad

Each case prints one JSON line (flushed, so the last line before a crash names the
case that crashed) with every call's raw FMI status (fmpy's wrappers hide fmi2Warning
and raise above it: the driver calls the functions directly) and the messages the FMU
logged during that call, and the outputs after initialization and after every step.
"""
from __future__ import annotations

import atexit
import ctypes
import json
import math
import os
import random
import shutil
import sys
import tempfile

from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer,
                       fmi2Real, fmi2ValueReference)

CALL_NAMES = {"setReal": "fmi2SetReal", "setInteger": "fmi2SetInteger", "setBoolean": "fmi2SetBoolean",
              "getReal": "fmi2GetReal", "getInteger": "fmi2GetInteger", "getBoolean": "fmi2GetBoolean"}
C_TYPES = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}


_EXTRACTED = ""


def _extraction_root():
    """One temporary folder for this process's extractions, removed at exit."""
    global _EXTRACTED
    if not _EXTRACTED:
        _EXTRACTED = tempfile.mkdtemp(prefix="standalone_driver_")
        atexit.register(shutil.rmtree, _EXTRACTED, True)
    return _EXTRACTED


class Host:
    """One instance of the FMU, every call's status and log lines recorded."""

    def __init__(self, fmu, name="driver"):
        self.md = read_model_description(fmu)
        unzipped = tempfile.mkdtemp(prefix="standalone_driver_", dir=_extraction_root())
        extract(fmu, unzipped)
        self.var = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v for v in self.md.modelVariables if v.causality == "output"]
        #: the order of read_outputs: the Real outputs, then the Boolean ones
        self.output_names = [v.name for kind in ("Real", "Boolean") for v in self.outputs if v.type == kind]
        self.log = []
        self.calls = []
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipped,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(
            lambda env, inst, status, cat, msg: self.log.append([status, msg.decode(errors="replace")]))
        self._cb = cb
        self.slave.instantiate(callbacks=cb, loggingOn=True)

    def raw(self, fname, *args):
        """Call fmi2<fname> with ctypes arguments; record and return its status."""
        self.log.clear()
        status = self.slave._functions[fname](self.slave.component, *args)
        self.calls.append([fname, status, list(self.log)])
        return status

    def set(self, names, values):
        """fmi2Set<Type> of variables of one type."""
        kind = self.var[names[0]].type
        vr = (fmi2ValueReference * len(names))(*[self.var[n].valueReference for n in names])
        return self.raw(f"fmi2Set{kind}", vr, len(names), (C_TYPES[kind] * len(names))(*values))

    def set_values(self, values: dict):
        """One set call per type for {name: value}."""
        by_type = {}
        for name, value in values.items():
            by_type.setdefault(self.var[name].type, []).append((name, value))
        for pairs in by_type.values():
            self.set([n for n, _ in pairs], [v for _, v in pairs])

    def get_vr(self, kind, vrs):
        arr = (C_TYPES[kind] * len(vrs))()
        status = self.raw(f"fmi2Get{kind}", (fmi2ValueReference * len(vrs))(*vrs), len(vrs), arr)
        return status, list(arr)

    def read_outputs(self):
        """Every output as a float (Booleans 0/1), or None if a get failed."""
        out = []
        for kind in ("Real", "Boolean"):
            vrs = [v.valueReference for v in self.outputs if v.type == kind]
            if vrs:
                status, values = self.get_vr(kind, vrs)
                if status > 1:
                    return None
                out += [float(x) for x in values]
        return out

    def start(self, parameters=(), start_time=0.0):
        self.raw("fmi2SetupExperiment", 0, 0.0, start_time, 0, 0.0)
        self.raw("fmi2EnterInitializationMode")
        if parameters:
            self.set_values(dict(parameters))
        return self.raw("fmi2ExitInitializationMode")

    def step(self, t, h):
        return self.raw("fmi2DoStep", t, h, 1)

    def reset(self):
        return self.raw("fmi2Reset")

    def record(self, case, **extra):
        record = dict(case=case, calls=self.calls, **extra)
        self.calls = []
        return record


def emit(record):
    print(json.dumps(record), flush=True)


def run_case(host, case):
    """A case: {"name", "parameters": {name: value}, "start", "steps": [[h, {input: value}]],
    "plant": optional first-order plant fed back (the PI test of test_fmi_crane_controller)}."""
    host.reset()
    t = case.get("start", 0.0)
    host.start(case.get("parameters", {}).items(), t)
    outputs = [host.read_outputs()]
    plant = case.get("plant")
    theta = plant["theta"] if plant else None
    for h, inputs in case["steps"]:
        inputs = dict(inputs)
        if plant:
            inputs[plant["input"]] = theta
        if inputs:
            host.set_values(inputs)
        host.step(t, h)
        t += h
        out = host.read_outputs()
        outputs.append(out)
        if plant and out is not None:
            y = out[host.output_names.index(plant["output"])]
            target = plant["theta0"] + plant["gain"] * y
            theta = target + (theta - target) * math.exp(-h / plant["tau"])
    host.raw("fmi2Terminate")
    emit(host.record(case["name"], outputs=outputs))


def cases_suite(fmu, path):
    with open(path) as f:
        cases = json.load(f)
    host = Host(fmu, "equivalence")
    for case in cases:
        run_case(host, case)
    host.slave.freeInstance()


def just_outside(bound, direction):
    return bound + direction * max(abs(bound) * 1e-6, 1e-9)


def parameters_suite(fmu):
    """Every parameter at its bounds, just beyond them, NaN and +-inf, set in
    initialization mode; then one step."""
    host = Host(fmu, "parameters")
    for v in host.md.modelVariables:
        if v.causality != "parameter" or v.type == "Boolean":
            continue
        lo, hi = float(v.min), float(v.max)
        if v.type == "Integer":
            values = {"min": int(lo), "max": int(hi), "below": int(lo) - 1, "above": int(hi) + 1,
                      "int_min": -2**31, "int_max": 2**31 - 1}
        else:
            values = {"min": lo, "max": hi, "below": just_outside(lo, -1), "above": just_outside(hi, +1),
                      "nan": math.nan, "+inf": math.inf, "-inf": -math.inf}
        for label, value in values.items():
            host.reset()
            host.start([(v.name, value)])
            host.step(0.0, 0.01)
            emit(host.record(f"{v.name}={label}", outputs=[host.read_outputs()]))


def lifecycle_suite(fmu):
    host = Host(fmu, "lifecycle")
    md = host.md
    n = len(md.modelVariables)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    real_out = next(v for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    real_in = next(v for v in md.modelVariables if v.causality == "input")
    fixed = next(v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real")
    one = (fmi2ValueReference * 1)

    def get_real(*refs):
        return host.get_vr("Real", list(refs))

    def set_real(ref, value):
        return host.raw("fmi2SetReal", one(ref), 1, (fmi2Real * 1)(value))

    cases = {
        "get_real_unknown_vr": lambda: get_real(n + 5),
        "get_real_huge_vr": lambda: get_real(2**32 - 1),
        "get_integer_of_real": lambda: host.get_vr("Integer", [real_out.valueReference]),
        "get_boolean_unknown_vr": lambda: host.get_vr("Boolean", [n]),
        "set_real_unknown_vr": lambda: set_real(n + 1, 1.0),
        "set_real_of_output": lambda: set_real(real_out.valueReference, 1.0),
        "set_real_outputs_and_input": lambda: host.raw("fmi2SetReal", (fmi2ValueReference * 3)(
            real_in.valueReference, real_out.valueReference, real_out.valueReference + 1), 3, (fmi2Real * 3)(0, 1, 2)),
        "set_input_nan": lambda: set_real(real_in.valueReference, math.nan),
        "set_input_inf": lambda: set_real(real_in.valueReference, math.inf),
        "set_fixed_after_init": lambda: set_real(fixed.valueReference, float(fixed.start)),
        "get_string": lambda: host.raw("fmi2GetString", one(0), 1, (ctypes.c_char_p * 1)()),
        "set_string": lambda: host.raw("fmi2SetString", one(0), 1, (ctypes.c_char_p * 1)(b"x")),
        "step_back_in_time": lambda: (host.step(0.0, 0.01), host.step(0.0, 0.01)),
        "step_gap_in_time": lambda: host.step(0.5, 0.01),
        "step_within_tolerance": lambda: host.step(1e-10, 0.01),
        "step_size_zero": lambda: host.step(0.0, 0.0),
        "step_size_negative": lambda: host.step(0.0, -0.01),
        "step_size_nan": lambda: host.step(0.0, math.nan),
        "step_size_inf": lambda: host.step(0.0, math.inf),
        "step_time_nan": lambda: host.step(math.nan, 0.01),
        "step_after_terminate": lambda: (host.raw("fmi2Terminate"), host.step(0.0, 0.01)),
        "set_after_terminate": lambda: (host.raw("fmi2Terminate"), set_real(real_in.valueReference, 0.0)),
        "get_after_terminate": lambda: (host.raw("fmi2Terminate"), get_real(real_out.valueReference)),
        "exit_init_twice": lambda: host.raw("fmi2ExitInitializationMode"),
        "enter_init_after_init": lambda: host.raw("fmi2EnterInitializationMode"),
        "setup_after_init": lambda: host.raw("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0),
        "terminate_twice": lambda: (host.raw("fmi2Terminate"), host.raw("fmi2Terminate")),
    }
    for label, action in cases.items():
        host.reset()
        host.start()
        host.calls = []
        action()
        if "step" not in label:        # after an error the instance refuses to step on
            host.step(0.0, 0.01)
        get_real(real_out.valueReference)
        host.raw("fmi2Terminate")
        emit(host.record(f"lifecycle:{label}"))
    # before initialization; a start time that is not finite; a value kept after a refused change
    for label, action in {"step_before_init": lambda: host.step(0.0, 0.01),
                          "setup_start_nan": lambda: host.raw("fmi2SetupExperiment", 0, 0.0, math.nan, 0, 0.0),
                          "step_in_init_mode": lambda: (host.raw("fmi2EnterInitializationMode"),
                                                        host.step(0.0, 0.01))}.items():
        host.reset()
        host.calls = []
        action()
        emit(host.record(f"lifecycle:{label}"))
    host.reset()
    host.start()
    host.calls = []
    other = float(fixed.max) if float(fixed.max) != float(fixed.start) else float(fixed.min)
    set_real(fixed.valueReference, other)
    _, kept = get_real(fixed.valueReference)
    emit(host.record("lifecycle:fixed_value_kept", kept=kept[0] == float(fixed.start)))
    # an error, then recovery by a state taken before it, and by a reset
    host.reset()
    host.start()
    state = ctypes.c_void_p()
    host.raw("fmi2GetFMUstate", ctypes.byref(state))
    host.step(0.5, 0.01)
    host.calls = []
    host.raw("fmi2SetFMUstate", state)
    host.step(0.0, 0.01)
    emit(host.record("lifecycle:recover_by_state"))
    host.raw("fmi2FreeFMUstate", ctypes.byref(state))
    host.step(0.5, 0.01)
    host.reset()
    host.calls = []
    host.start()
    host.step(0.0, 0.01)
    emit(host.record("lifecycle:recover_by_reset"))
    # time of the last completed step, and fmi2Terminated after a refused step
    real_status, bool_status = fmi2Real(), fmi2Boolean()
    host.calls = []
    host.raw("fmi2GetRealStatus", 2, ctypes.byref(real_status))
    host.step(0.01, -1.0)
    host.raw("fmi2GetBooleanStatus", 3, ctypes.byref(bool_status))  # fmi2Terminated
    emit(host.record("lifecycle:status", last_time=real_status.value, terminated=bool_status.value))
    host.raw("fmi2Terminate")
    host.slave.freeInstance()


def _state_bytes(host, handle):
    size = ctypes.c_size_t()
    host.raw("fmi2SerializedFMUstateSize", handle, ctypes.byref(size))
    buffer = ctypes.create_string_buffer(size.value)
    host.raw("fmi2SerializeFMUstate", handle, buffer, size.value)
    return buffer.raw


def _deserialize(host, data):
    handle = ctypes.c_void_p()
    buffer = ctypes.create_string_buffer(data, len(data)) if data else None
    status = host.raw("fmi2DeSerializeFMUstate", buffer, len(data), ctypes.byref(handle))
    return status, handle


def states_suite(fmu, other_fmu, crafted):
    """A good state round trip, then bytes that must be refused; ``crafted`` builds
    well-formed records with bad contents (crane_fmi.fmu_state)."""
    host = Host(fmu, "states")
    host.start()
    host.step(0.0, 0.01)
    handle = ctypes.c_void_p()
    host.raw("fmi2GetFMUstate", ctypes.byref(handle))
    blob = _state_bytes(host, handle)
    host.step(0.01, 0.01)
    reference = host.read_outputs()
    short = ctypes.create_string_buffer(len(blob))
    host.calls = []
    host.raw("fmi2SerializeFMUstate", handle, short, len(blob) - 1)
    emit(host.record("state:serialize_short_buffer"))
    foreign_host = Host(other_fmu, "foreign")
    foreign_host.start()
    fh = ctypes.c_void_p()
    foreign_host.raw("fmi2GetFMUstate", ctypes.byref(fh))
    foreign = _state_bytes(foreign_host, fh)
    flipped = bytearray(blob)
    flipped[len(blob) // 2] ^= 0x40
    blobs = {"empty": b"", "garbage": random.Random(997).randbytes(997), "zeros": bytes(4096), "truncated": blob[:-9],
             "header_only": blob[:40], "padded": blob + b"\0" * 8, "foreign": foreign, "tampered": bytes(flipped),
             "magic_only": b"CRANEFMU", "json": b'{"values": [1, 2, 3]}'}
    blobs.update(crafted(blob, len(host.md.modelVariables)))
    for label, data in blobs.items():
        host.reset()
        host.start()
        host.calls = []
        status, h = _deserialize(host, data)
        if status <= 1:
            host.raw("fmi2SetFMUstate", h)
        host.step(0.0, 0.01)
        emit(host.record(f"state:{label}"))
    for label in ("fresh", "used"):
        host.reset()
        if label == "used":
            host.start()
            host.step(0.0, 0.01)
        host.calls = []
        status, h = _deserialize(host, blob)
        host.raw("fmi2SetFMUstate", h)
        host.step(0.01, 0.01)
        emit(host.record(f"state:good_{label}", same=host.read_outputs() == reference))
    host.calls = []                     # a state of another instance's handle
    host.raw("fmi2SetFMUstate", fh)
    emit(host.record("state:other_instance_handle"))
    host.slave.freeInstance()


def crafted_states(blob, n_values):
    """Well-formed records (this FMU's identity, good checksum) with contents to refuse."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fmu_src"))
    from crane_fmi import fmu_state
    identity = blob[12:28]
    good = fmu_state.decode(blob, identity, n_values)
    out = {}
    values = good.values.copy()
    values[0] = math.nan
    out["crafted_nan_value"] = fmu_state.encode(identity, good._replace(values=values))
    out["crafted_model_too_short"] = fmu_state.encode(identity, good._replace(model=good.model[:-1]))
    out["crafted_model_inf"] = fmu_state.encode(identity, good._replace(model=good.model * math.inf))
    out["crafted_failed_flag"] = fmu_state.encode(identity, good._replace(flags=good.flags | fmu_state.FAILED))
    out["crafted_unknown_flag"] = fmu_state.encode(identity, good._replace(flags=good.flags | 64))
    out["crafted_time_nan"] = fmu_state.encode(identity, good._replace(time=math.nan))
    huge = bytearray(blob)
    huge[36:40] = (2**31).to_bytes(4, "little")       # n_values: a header asking for 16 GB
    out["crafted_huge_count"] = bytes(huge)
    return out


def crafted_parameter(blob, n_values, index, value):
    """The good record with one value replaced (a parameter out of its range)."""
    from crane_fmi import fmu_state
    identity = blob[12:28]
    good = fmu_state.decode(blob, identity, n_values)
    values = good.values.copy()
    values[index] = value
    return fmu_state.encode(identity, good._replace(values=values))


def main(argv):
    suite, fmu = argv[0], argv[1]
    if suite == "cases":
        cases_suite(fmu, argv[2])
    elif suite == "parameters":
        parameters_suite(fmu)
    elif suite == "lifecycle":
        lifecycle_suite(fmu)
    elif suite == "states":
        def crafted(blob, n):
            out = crafted_states(blob, n)
            md = read_model_description(fmu)
            p = next(i for i, v in enumerate(md.modelVariables) if v.causality == "parameter" and v.type == "Real")
            out["crafted_parameter_out_of_range"] = crafted_parameter(blob, n, p, float(md.modelVariables[p].max) * 2 + 1)
            return out
        states_suite(fmu, argv[2], crafted)
    else:
        raise SystemExit(f"unknown suite {suite}")
    emit({"case": "end"})
    if read_model_description(fmu).coSimulation.needsExecutionTool:
        # the pythonfmu flavour's library aborts now and then when this process shuts down
        # after its instances were freed (glibc: "corrupted double-linked list", 4 of 10
        # runs of the lifecycle suite on CraneController); that is not what is tested
        # here: every case ran (the "end" record), so skip the interpreter's shutdown
        shutil.rmtree(_EXTRACTED, ignore_errors=True) if _EXTRACTED else None
        os._exit(0)


if __name__ == "__main__":
    main(sys.argv[1:])
