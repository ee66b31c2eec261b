"""Drive a built FMU as a hostile host would, through fmpy's FMU2Slave, in this process.

Run by tests/test_hostile_fmu.py in a subprocess, so that a crash (segfault, abort)
fails the test instead of the test session.  Usage::

    python hostile_driver.py SUITE FMU [ARG]

prints one JSON object per case and flushes after each, so the last line before a
crash names the case that crashed.  Every record carries the FMI status of each call
(0 OK, 2 Discard, 3 Error, 4 Fatal) and the messages the FMU logged with status error.
"""
from __future__ import annotations

import json
import ctypes
import math
import os
import pickle
import sys

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

INT_MAX = 2**31 - 1


class Host:
    """One FMU2Slave instance with its log captured."""

    def __init__(self, md, unzipped, name="hostile", guid=None, messages=None):
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.var = {v.name: v for v in md.modelVariables}
        self.messages = messages if messages is not None else []
        self.slave = FMU2Slave(guid=md.guid if guid is None else guid, unzipDirectory=unzipped,
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(
            lambda env, inst, status, cat, msg: self.messages.append((status, msg.decode(errors="replace"))))
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._cb = cb
        self.slave.instantiate(callbacks=cb, loggingOn=True)
        self.statuses = []

    def call(self, name, *args):
        """Call ``slave.name(*args)``; record and return (status, result)."""
        try:
            result = getattr(self.slave, name)(*args)
            status = 0
        except FMICallException as exc:
            result, status = None, exc.status
        self.statuses.append((name, status))
        return status, result

    def errors(self):
        return [m for s, m in self.messages if s >= 3]

    def set(self, name, value):
        v = self.var[name]
        kind = {"Integer": "setInteger", "Boolean": "setBoolean"}.get(v.type, "setReal")
        return self.call(kind, [v.valueReference], [value])

    def start(self, parameters=()):
        self.messages.clear()
        self.statuses.clear()
        self.call("setupExperiment", None, 0.0)
        self.call("enterInitializationMode")
        for name, value in parameters:
            self.set(name, value)
        self.call("exitInitializationMode")

    def outputs(self):
        reals = [v.valueReference for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]
        return self.call("getReal", reals)[1]

    def record(self, case, **extra):
        worst = max([s for _, s in self.statuses] or [0])
        return dict(case=case, worst=worst, statuses=self.statuses[:], errors=self.errors(), **extra)


def emit(record):
    print(json.dumps(record), flush=True)


def just_outside(bound, direction):
    return bound + direction * max(abs(bound) * 1e-6, 1e-9)


def parameter_cases(host):
    """Every parameter at min, max, just outside, NaN, +-inf (Integers: min, max, +-1
    outside, the int range's ends; Booleans: both values)."""
    for v in host.md.modelVariables:
        if v.causality != "parameter":
            continue
        lo = None if v.min is None else float(v.min)
        hi = None if v.max is None else float(v.max)
        if v.type == "Boolean":
            values = [("true", True, True), ("false", False, True)]
        elif v.type == "Integer":
            values = [("min", int(lo), True), ("max", int(hi), True), ("below", int(lo) - 1, False),
                      ("above", int(hi) + 1, False), ("int_min", -INT_MAX - 1, False), ("int_max", INT_MAX, False)]
        else:
            values = [("nan", math.nan, False), ("+inf", math.inf, False), ("-inf", -math.inf, False)]
            if lo is not None:
                values += [("min", lo, True), ("below", just_outside(lo, -1), False)]
            if hi is not None:
                values += [("max", hi, True), ("above", just_outside(hi, +1), False)]
        for label, value, inside in values:
            host.call("reset")
            host.start([(v.name, value)])
            host.call("doStep", 0.0, 0.01)
            out = host.outputs()
            finite = out is not None and all(math.isfinite(x) for x in out)
            emit(host.record(f"{v.name}={label}", parameter=v.name, value=repr(value), inside=inside,
                             finite=finite))


class Boom:
    """Unpickling this object would create a file: the proof that a state was unpickled."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def state_cases(host, other_fmu, marker):
    """Serialized states: a good one round trip, then garbage that must be refused."""
    host.start()
    host.call("doStep", 0.0, 0.01)
    _, state = host.call("getFMUstate")
    _, blob = host.call("serializeFMUstate", state)
    host.call("doStep", 0.01, 0.01)
    ref = host.outputs()
    blob = bytes(blob)
    other = extract(other_fmu)
    foreign_host = Host(read_model_description(other_fmu), other, "foreign")
    foreign_host.start()
    _, fs = foreign_host.call("getFMUstate")
    _, foreign = foreign_host.call("serializeFMUstate", fs)
    flipped = bytearray(blob)
    flipped[len(blob) // 2] ^= 0x40
    pickled = pickle.dumps({"values": Boom(marker)})
    blobs = {
        "empty": b"", "garbage": os.urandom(997), "zeros": bytes(4096),
        "truncated": blob[:-9], "header_only": blob[:40], "padded": blob + b"\0" * 8,
        "foreign": bytes(foreign), "tampered": bytes(flipped), "crafted_pickle": pickled,
        "json": b'{"values": [1, 2, 3]}', "magic_only": b"CRANEFMU",
    }
    blobs.update(crafted_states(blob, host))
    for label, data in blobs.items():
        host.call("reset")
        host.start()
        host.statuses.clear()
        host.messages.clear()
        status, handle = host.call("deSerializeFMUstate", data)
        if handle is not None:
            host.call("setFMUstate", handle)
        host.call("doStep", 0.0, 0.01)
        host.call("getReal", [0])
        host.call("terminate")
        step = [s for name, s in host.statuses if name == "doStep"]
        emit(host.record(f"state:{label}", step_status=step[0], marker_exists=os.path.exists(marker)))
    # the good blob still restores exactly, into a fresh and into a used instance
    for label in ("fresh", "used"):
        host.call("reset")
        if label == "used":
            host.start()
        host.statuses.clear()
        host.messages.clear()
        status, handle = host.call("deSerializeFMUstate", blob)
        host.call("setFMUstate", handle)
        host.call("doStep", 0.01, 0.01)
        out = host.outputs()
        emit(host.record(f"state:good_{label}", same=out == ref))
    if "load.mass" in host.vr:
        parameter_consistency(host, "load.mass", 1000.0)


def crafted_states(blob, host):
    """Well-formed records (right identity, checksum) with contents the FMU must refuse."""
    from crane_fmi import fmu_state
    identity = blob[12:28]
    good = fmu_state.decode(blob, identity, len(host.md.modelVariables))
    params = [i for i, v in enumerate(host.md.modelVariables)
              if v.causality == "parameter" and v.type == "Real" and v.max is not None]
    out = {}
    values = good.values.copy()
    values[0] = math.nan
    out["crafted_nan_value"] = fmu_state.encode(identity, good._replace(values=values))
    values = good.values.copy()
    values[params[0]] = float(host.md.modelVariables[params[0]].max) * 2 + 1
    out["crafted_parameter_out_of_range"] = fmu_state.encode(identity, good._replace(values=values))
    out["crafted_model_too_short"] = fmu_state.encode(identity, good._replace(model=good.model[:-1]))
    out["crafted_model_inf"] = fmu_state.encode(identity, good._replace(model=good.model * math.inf))
    out["crafted_failed_flag"] = fmu_state.encode(identity, good._replace(flags=good.flags | fmu_state.FAILED))
    out["crafted_unknown_flag"] = fmu_state.encode(identity, good._replace(flags=good.flags | 64))
    out["crafted_time_nan"] = fmu_state.encode(identity, good._replace(time=math.nan))
    if "load.mass" in host.vr:   # the crane: a sub-step that would make one step run for ever
        model = good.model.copy()
        model[2] = 1e-300
        out["crafted_sub_step"] = fmu_state.encode(identity, good._replace(model=model))
    huge = bytearray(blob)
    huge[36:40] = (2**31).to_bytes(4, "little")       # n_values: a header asking for 16 GB
    out["crafted_huge_count"] = bytes(huge)
    return out


def parameter_consistency(host, name, value, h=0.01):
    """A state taken with ``name`` = ``value`` restored into an instance initialized with the
    default: the continuation must be the original one (the model rebuilt), bit for bit."""
    host.call("reset")
    host.start([(name, value)])
    for k in range(5):
        host.call("doStep", k * h, h)
    _, state = host.call("getFMUstate")
    _, blob = host.call("serializeFMUstate", state)
    host.call("doStep", 5 * h, h)
    ref = host.outputs()
    host.call("reset")
    host.start()
    for k in range(3):
        host.call("doStep", k * h, h)
    _, handle = host.call("deSerializeFMUstate", bytes(blob))
    host.call("setFMUstate", handle)
    host.call("doStep", 5 * h, h)
    out = host.outputs()
    _, read_back = host.call("getReal", [host.vr[name]])
    emit(host.record(f"state:other_{name}", same=out == ref, read_back=read_back[0], value=value))


def serialize_short(host):
    """fmi2SerializeFMUstate into a buffer one byte shorter than the state."""
    _, state = host.call("getFMUstate")
    size = ctypes.c_size_t()
    host.slave.fmi2SerializedFMUstateSize(host.slave.component, state, ctypes.byref(size))
    buffer = ctypes.create_string_buffer(size.value)
    return host.call("fmi2SerializeFMUstate", host.slave.component, state, buffer, size.value - 1)


def lifecycle_cases(host):
    """Calls out of order, of the wrong type or with unknown references."""
    md = host.md
    n = len(md.modelVariables)
    real_out = next(v for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    real_in = next((v for v in md.modelVariables if v.causality == "input"), None)
    fixed = next(v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"
                 and v.variability == "fixed")
    cases = {
        "get_string": lambda: host.call("getString", [0]),
        "set_string": lambda: host.call("setString", [0], ["x"]),
        "get_string_unknown_vr": lambda: host.call("getString", [n + 5]),
        "get_real_unknown_vr": lambda: host.call("getReal", [n + 5]),
        "get_real_huge_vr": lambda: host.call("getReal", [2**32 - 1]),
        "get_integer_of_real": lambda: host.call("getInteger", [real_out.valueReference]),
        "get_boolean_unknown_vr": lambda: host.call("getBoolean", [n]),
        "set_real_unknown_vr": lambda: host.call("setReal", [n + 1], [1.0]),
        "set_real_of_output": lambda: host.call("setReal", [real_out.valueReference], [1.0]),
        "set_integer_unknown_vr": lambda: host.call("setInteger", [n + 1], [1]),
        "set_boolean_unknown_vr": lambda: host.call("setBoolean", [n + 1], [True]),
        "set_fixed_after_init": lambda: host.call("setReal", [fixed.valueReference], [float(fixed.start)]),
        "step_back_in_time": lambda: (host.call("doStep", 0.0, 0.01), host.call("doStep", 0.0, 0.01)),
        "step_gap_in_time": lambda: host.call("doStep", 0.5, 0.01),
        "step_size_zero": lambda: host.call("doStep", 0.0, 0.0),
        "step_size_negative": lambda: host.call("doStep", 0.0, -0.01),
        "step_size_nan": lambda: host.call("doStep", 0.0, math.nan),
        "step_size_inf": lambda: host.call("doStep", 0.0, math.inf),
        "step_time_nan": lambda: host.call("doStep", math.nan, 0.01),
        "step_after_terminate": lambda: (host.call("terminate"), host.call("doStep", 0.0, 0.01)),
        "set_after_terminate": lambda: (host.call("terminate"), host.call("setReal", [
            (real_in or fixed).valueReference], [0.0])),
        "exit_init_twice": lambda: host.call("exitInitializationMode"),
        "setup_after_init": lambda: host.call("setupExperiment", None, 0.0),
        "get_state_only": lambda: host.call("getFMUstate"),
        "serialize_short_buffer": lambda: serialize_short(host),
    }
    for label, action in cases.items():
        host.call("reset")
        host.start()
        host.statuses.clear()
        host.messages.clear()
        action()
        if "step" not in label:        # the instance refuses to go on after an error
            host.call("doStep", 0.0, 0.01)
        tail = [host.call("getReal", [real_out.valueReference]), host.call("terminate")]
        emit(host.record(f"lifecycle:{label}", after=[s for s, _ in tail]))
    # before initialization, and a value that must stay after a refused change
    host.call("reset")
    host.statuses.clear()
    host.messages.clear()
    host.call("doStep", 0.0, 0.01)
    emit(host.record("lifecycle:step_before_init"))
    host.call("reset")
    host.start()
    host.messages.clear()
    other = float(fixed.max) if float(fixed.max) != float(fixed.start) else float(fixed.min)
    host.call("setReal", [fixed.valueReference], [other])
    _, kept = host.call("getReal", [fixed.valueReference])
    emit(host.record("lifecycle:fixed_value_kept", kept=kept[0] == float(fixed.start)))
    # after an error: recovering through a state taken before it, and a reset
    host.call("reset")
    host.start()
    _, state = host.call("getFMUstate")
    host.call("getString", [0])
    host.statuses.clear()
    host.call("setFMUstate", state)
    host.call("doStep", 0.0, 0.01)
    emit(host.record("lifecycle:recover_by_state"))
    host.call("getString", [0])
    host.call("reset")
    host.statuses.clear()
    host.start()
    host.call("doStep", 0.0, 0.01)
    emit(host.record("lifecycle:recover_by_reset"))
    host.call("terminate")
    host.call("freeInstance")
    emit({"case": "lifecycle:free_after_all"})


def rigid_rope_landing(host, h=0.01):
    """Winch paying out a 3 t load 0.6 m above the ground on a rigid rope for 3 s, then
    hauling in for 3 s: the rope goes slack on the landed load and lifts it again."""
    host.start([("load.mass", 3000.0), ("hoist.mode", 0), ("load.lift_case", 1),
                ("hoist.rope_length_start", 11.0)])
    reals = ["rope.force", "boom.tip.z", "energy.dissipated"]
    flags = ["rope.slack", "load.on_ground", "stability.tipped"]
    vr_reals, vr_flags = [host.vr[n] for n in reals], [host.vr[n] for n in flags]
    host.set("hoist.speed_cmd", -0.5)
    t, rows = 0.0, []
    for k in range(600):
        if k == 300:
            host.set("hoist.speed_cmd", 0.5)
        status, _ = host.call("doStep", t, h)
        if status:
            break
        t += h
        rows.append(list(host.call("getReal", vr_reals)[1]) + [float(b) for b in host.call("getBoolean", vr_flags)[1]])
    emit(host.record("rigid_rope", t=t, names=reals + flags, rows=rows))


def project_modules():
    """{name: module} of the project's packages loaded in this process."""
    return {k: m for k, m in sys.modules.items() if k.split(".")[0] in ("crane_fmi", "crane_parts", "truck_crane")}


def run_once(md, unzipped, case, **extra):
    """Instantiate, initialize, one step, terminate, free; the record."""
    host = Host(md, unzipped, case)
    host.start()
    host.call("doStep", 0.0, 0.01)
    host.call("terminate")
    record = host.record(case, log=[m for _, m in host.messages], **extra)
    host.slave.freeInstance()
    return record


def reextraction_cases(fmu, md, package, physics_file):
    """Extractions of one FMU in one process, as a host calling simulate_fmu in a loop."""
    import shutil
    first = str(extract(fmu))
    emit(run_once(md, first, "first"))
    loaded = project_modules()
    shutil.rmtree(first)       # fmpy deletes each extraction after the run
    again = str(extract(fmu))
    record = run_once(md, again, "again")
    now = project_modules()
    emit(dict(record, new=sorted(k for k in now if now[k] is not loaded.get(k)),
              kept=sorted(k for k in loaded if now.get(k) is loaded[k])))
    shutil.rmtree(again)
    missing = str(extract(fmu))  # same build, its own package removed: not the loaded copy
    shutil.rmtree(os.path.join(missing, "resources", package))
    emit(run_once(md, missing, "missing_bundle"))
    gone = str(extract(fmu))     # same build, one bundled physics file removed
    os.remove(os.path.join(gone, "resources", *physics_file.split("/")))
    emit(run_once(md, gone, "missing_file"))
    other = str(extract(fmu))    # another digest file, the same slave module and package bytes
    with open(os.path.join(other, "resources", "bundle_digest.txt"), "w") as f:
        f.write("0" * 64)
    record = run_once(md, other, "other_build")
    emit(dict(record, own=sorted(k for k, m in project_modules().items()
                                 if (getattr(m, "__file__", None) or "").startswith(other + os.sep))))


def builds_cases(official, marked, changed):
    """Three builds of TruckCrane in one process: the official one, one whose slave
    module marks an output in __init__ (same packages), one with other bytes in its
    truck_crane package. Each slave class is its own build's; the third is refused."""
    def host_of(fmu, name):
        md = read_model_description(fmu)
        return Host(md, str(extract(fmu)), name), md
    first, md = host_of(official, "official")
    out = next(v for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    second, _ = host_of(marked, "marked")
    before_init = [h.call("getReal", [out.valueReference])[1][0] for h in (first, second)]
    for h in (first, second):
        h.start()
        h.call("doStep", 0.0, 0.01)
    emit(dict(case="builds:own_code", before_init=before_init,
              worst=[max(s for _, s in h.statuses) for h in (first, second)],
              slave_modules=sorted(k for k in sys.modules if k.startswith("truck_crane_slave")),
              logs=[h.errors() for h in (first, second)]))
    modules = dict(project_modules())
    third, _ = host_of(changed, "changed")
    third.start()
    third.call("doStep", 0.0, 0.01)
    emit(third.record("builds:changed_package", log=third.errors(),
                      modules_changed=sorted(k for k, m in project_modules().items() if modules.get(k) is not m),
                      digests=[open(os.path.join(str(h.slave.unzipDirectory), "resources", "bundle_digest.txt")).read()
                               for h in (first, third)]))
    first.statuses.clear()
    first.call("doStep", 0.01, 0.01)       # the first build runs on, on its own modules
    emit(first.record("builds:first_after", truck_crane=os.path.abspath(sys.modules["truck_crane.simulator"].__file__),
                      first_dir=os.path.abspath(str(first.slave.unzipDirectory))))


def sequence_cases(fmus):
    """fmpy.simulate_fmu of each FMU in turn, in one process (each extraction is
    deleted after its run): the later FMUs reuse the same bytes of crane_fmi that
    the first one imported, and import what it did not from their own extraction."""
    from fmpy import simulate_fmu
    seen = {}
    for fmu in fmus:
        result = simulate_fmu(fmu, stop_time=0.1, output_interval=0.01)
        module = sys.modules.get("crane_fmi.slave_base")
        emit(dict(case=f"sequence:{os.path.basename(fmu)}", t_end=float(result["time"][-1]),
                  slave_base_as_before=bool(seen) and all(m is module for m in seen.values())))
        seen[fmu] = module


def classes_cases(md, unzipped, n=15):
    """n instantiate/initialize/step/free cycles of one extraction: pythonfmu runs the
    slave module again each time; one slave class stays (bundle_guard.ReusedSlaveClass)
    and its module's namespace lives on (pythonfmu releases a reference to it each time)."""
    import gc
    worst = [run_once(md, unzipped, f"cycle{i}")["worst"] for i in range(n)]
    gc.collect()
    name = md.coSimulation.modelIdentifier
    found = [o for o in gc.get_objects() if isinstance(o, type) and o.__name__ == name
             and any(b.__name__ == "Fmi2Slave" for b in o.__mro__[1:])]
    # the stand-in pythonfmu's findClass is shown (pythonfmu_compat._find_class_namespace)
    stand_in = [o for o in found if type(o).__name__ == "_FindClassStandIn"]
    emit(dict(case="classes", worst=worst, classes=len(found) - len(stand_in), stand_ins=len(stand_in)))


def main(argv):
    suite, fmu = argv[1], argv[2]
    if suite == "classes":
        classes_cases(read_model_description(fmu), str(extract(fmu)))
        emit({"case": "done"})
        return 0
    if suite in ("builds", "sequence"):
        builds_cases(*argv[2:5]) if suite == "builds" else sequence_cases(argv[2:])
        emit({"case": "done"})
        return 0
    unzipped = extract(fmu)
    md = read_model_description(fmu)
    host = Host(md, unzipped) if suite != "unbundled" else None
    if suite == "parameters":
        parameter_cases(host)
    elif suite == "unbundled":     # the FMU's own physics package deleted from resources/
        import shutil
        shutil.rmtree(os.path.join(unzipped, "resources", argv[3]))
        host = Host(md, unzipped, "unbundled")
        host.start()
        host.call("doStep", 0.0, 0.01)
        emit(host.record("unbundled"))
    elif suite == "lifecycle":
        lifecycle_cases(host)
    elif suite == "states":
        state_cases(host, argv[3], argv[4])
    elif suite == "reextraction":
        reextraction_cases(fmu, md, argv[3], argv[4])
    elif suite == "rigid_rope":    # hoist.mode 0 paying out until the load lands
        rigid_rope_landing(host)
    emit({"case": "done"})
    return 0


if __name__ == "__main__":
    status = main(sys.argv)
    sys.stdout.flush()
    # skip the C exit handlers: pythonfmu 0.7.0's library destructor reads freed memory
    # at process exit (valgrind: finalizePythonInterpreter after the static destructors),
    # which aborts some processes after all cases ran; not a fault of the FMU under test
    os._exit(status)
