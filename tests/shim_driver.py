"""Calls only a C host can make, sent through fmpy's FMU2Slave to the FMU's C shim
(crane_fmi/shim_src): wrong GUIDs, NULL and garbage pointers, String calls, calls
after fmi2Fatal. Run by tests/test_fmu_shim.py in a subprocess (a crash fails the
test); prints one JSON record per case, like hostile_driver.py.

    python shim_driver.py guid|pointers|fatal|unload FMU
    python shim_driver.py registry FMU OTHER_FMU
"""
from __future__ import annotations

import ctypes
import math
import os
import sys
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p, cast

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Boolean, fmi2FMUstate, fmi2Integer, fmi2Real, fmi2String, fmi2ValueReference

from hostile_driver import Host, emit

GARBAGE = 0x10        # an address no process maps: pythonfmu reading a string there would crash


def status_of(function, *args):
    """FMI status of one raw call (fmpy raises above fmi2Warning)."""
    try:
        function(*args)
        return 0
    except FMICallException as exc:
        return exc.status


def guid_cases(md, unzipped):
    """fmi2Instantiate with GUIDs other than the FMU's, then with its own."""
    own = md.guid
    wrong = {
        "other": "00000000-0000-0000-0000-000000000000",
        "one_char_changed": own[:-1] + ("0" if own[-1] != "0" else "1"),
        "empty": "", "braced": "{" + own + "}", "trailing_space": own + " ",
        "upper_case": own.upper() if own.upper() != own else own + "X",
        "printf_format": "%s%s%n%x", "long": "x" * 10000, "non_ascii": "gu\u00efd\u2603",
    }
    for label, guid in wrong.items():
        messages = []
        try:
            Host(md, unzipped, f"guid_{label}", guid=guid, messages=messages)
            instantiated = True
        except Exception:           # fmpy: "Failed to instantiate model" (fmi2Instantiate gave NULL)
            instantiated = False
        emit(dict(case=f"guid:{label}", instantiated=instantiated, guid=guid[:100], own=own,
                  log=[m for _, m in messages]))
    # NULL arguments and the wrong type, through the raw function
    host = Host(md, unzipped, "raw")
    uri = f"file://{os.path.abspath(unzipped)}/resources".encode()
    raw = {
        "guid_null": (b"raw", 1, None, uri), "instance_name_null": (None, 1, own.encode(), uri),
        "resources_null": (b"raw", 1, own.encode(), None), "model_exchange": (b"raw", 0, own.encode(), uri),
    }
    for label, (name, kind, guid, resources) in raw.items():
        host.messages.clear()
        component = host.slave.fmi2Instantiate(name, kind, guid, resources, byref(host._cb), 0, 0)
        emit(dict(case=f"guid:{label}", instantiated=bool(component), log=[m for _, m in host.messages]))
    host.start()                   # the FMU's own GUID: works
    host.call("doStep", 0.0, 0.01)
    emit(host.record("guid:own", outputs_finite=all(math.isfinite(x) for x in host.outputs())))


def pointer_cases(md, unzipped):
    """NULL and garbage pointers and String calls on an initialized instance: each
    refused with fmi2Error and a log line; the instance steps on afterwards."""
    host = Host(md, unzipped, "pointers")
    host.start()
    s, c = host.slave, host.slave.component
    real_out = next(v for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    vr1 = (fmi2ValueReference * 1)(real_out.valueReference)
    vr2 = (fmi2ValueReference * 2)(0, 1)
    garbage = (fmi2String * 2)(cast(c_void_p(GARBAGE), c_char_p), cast(c_void_p(GARBAGE + 8), c_char_p))
    strings_out = (fmi2String * 2)()
    state = fmi2FMUstate()
    s.fmi2GetFMUstate(c, byref(state))
    size = c_size_t()
    null_state = fmi2FMUstate()
    cases = {
        # String calls: this FMU has no Strings; nvr 0 is a valid empty call
        "get_string_none": (0, s.fmi2GetString, c, None, 0, None),
        "set_string_none": (0, s.fmi2SetString, c, None, 0, None),
        "get_string_vr0": (3, s.fmi2GetString, c, vr2, 2, strings_out),
        "set_string_garbage_pointers": (3, s.fmi2SetString, c, vr2, 2, garbage),
        "set_string_value_null": (3, s.fmi2SetString, c, vr2, 2, None),
        "set_string_garbage_array": (3, s.fmi2SetString, c, vr2, 2, cast(c_void_p(GARBAGE), POINTER(fmi2String))),
        "get_string_vr_null": (3, s.fmi2GetString, c, None, 3, strings_out),
        # value arrays
        "get_real_value_null": (3, s.fmi2GetReal, c, vr1, 1, None),
        "get_real_vr_null": (3, s.fmi2GetReal, c, None, 1, (fmi2Real * 1)()),
        "set_real_value_null": (3, s.fmi2SetReal, c, vr1, 1, None),
        "get_integer_value_null": (3, s.fmi2GetInteger, c, vr1, 1, None),
        "set_integer_vr_null": (3, s.fmi2SetInteger, c, None, 1, (fmi2Integer * 1)()),
        "get_boolean_value_null": (3, s.fmi2GetBoolean, c, vr1, 1, None),
        "set_boolean_value_null": (3, s.fmi2SetBoolean, c, vr1, 1, None),
        "get_real_none": (0, s.fmi2GetReal, c, None, 0, None),
        # logging categories
        "debug_logging_categories_null": (3, s.fmi2SetDebugLogging, c, 1, 2, None),
        "debug_logging_category_null": (3, s.fmi2SetDebugLogging, c, 1, 2, (fmi2String * 2)(b"logAll", None)),
        # FMU states
        "get_state_null": (3, s.fmi2GetFMUstate, c, None),
        "set_state_null": (3, s.fmi2SetFMUstate, c, None),
        "free_state_null": (3, s.fmi2FreeFMUstate, c, None),
        "free_state_pointing_to_null": (0, s.fmi2FreeFMUstate, c, byref(null_state)),
        "state_size_null": (3, s.fmi2SerializedFMUstateSize, c, state, None),
        "state_size_of_null": (3, s.fmi2SerializedFMUstateSize, c, None, byref(size)),
        "serialize_bytes_null": (3, s.fmi2SerializeFMUstate, c, state, None, 100),
        "deserialize_bytes_null": (3, s.fmi2DeSerializeFMUstate, c, None, 100, byref(null_state)),
        "deserialize_state_null": (3, s.fmi2DeSerializeFMUstate, c, (ctypes.c_char * 4)(), 4, None),
        # status inquiries
        "real_status_null": (3, s.fmi2GetRealStatus, c, 2, None),
        "boolean_status_null": (3, s.fmi2GetBooleanStatus, c, 3, None),
        "status_null": (3, s.fmi2GetStatus, c, 0, None),
        "string_status_null": (3, s.fmi2GetStringStatus, c, 1, None),
        # no instance: logged through the latest live instance's logger
        "step_no_instance": (3, s.fmi2DoStep, None, 0.0, 0.01, 1),
        "get_real_no_instance": (3, s.fmi2GetReal, None, vr1, 1, (fmi2Real * 1)()),
        "terminate_no_instance": (3, s.fmi2Terminate, None),
    }
    t = 0.0
    for label, (expected, function, *args) in cases.items():
        host.messages.clear()
        status = status_of(function, *args)
        step = status_of(s.fmi2DoStep, c, t, 0.01, 1)       # the instance steps on
        t += 0.01
        emit(dict(case=f"pointers:{label}", status=status, expected=expected, step=step,
                  log=[m for _, m in host.messages]))
    s.fmi2FreeInstance(None)                               # ignored
    out = host.outputs()
    emit(dict(case="pointers:after_all", finite=all(math.isfinite(x) for x in out), t=t,
              free_null=True, log=[m for _, m in host.messages]))


def fatal_cases(md, unzipped):
    """An FMU whose slave raises in do_step (pythonfmu answers fmi2Fatal): every later
    call on that instance is refused, fmi2FreeInstance is not passed on, another
    instance in the same process still works, and the process exits cleanly."""
    host = Host(md, unzipped, "fatal")
    other = Host(md, unzipped, "other")
    host.start()
    other.start()
    s, c = host.slave, host.slave.component
    vr = (fmi2ValueReference * 1)(0)
    value = (fmi2Real * 1)()
    flag = fmi2Boolean()
    first = status_of(s.fmi2DoStep, c, 0.0, 0.1, 1)
    host.messages.clear()
    later = {
        "getReal": status_of(s.fmi2GetReal, c, vr, 1, value),
        "setReal": status_of(s.fmi2SetReal, c, vr, 1, value),
        "doStep": status_of(s.fmi2DoStep, c, 0.1, 0.1, 1),
        "getBooleanStatus": status_of(s.fmi2GetBooleanStatus, c, 3, byref(flag)),
        "reset": status_of(s.fmi2Reset, c),
        "terminate": status_of(s.fmi2Terminate, c),
    }
    refusals = [m for _, m in host.messages]
    s.fmi2FreeInstance(c)
    freed = [m for _, m in host.messages][len(refusals):]
    other_value = status_of(other.slave.fmi2GetReal, other.slave.component, vr, 1, value), value[0]
    emit(dict(case="fatal", first=first, later=later, refusals=refusals, freed=freed,
              other=list(other_value)))


def unload_cases(md, unzipped, fmu):
    """fmpy's freeInstance unloads the FMU's binary (the shim): pythonfmu's library
    beside it must go too, or a host running the FMU from fresh extractions keeps
    one copy per run (simulate_fmu in a loop). The first copy loaded in a process
    stays whatever happens (its C++ unique symbols pin it), so: a second extraction."""
    def mapped(directory):
        inner = os.path.realpath(os.path.join(directory, "binaries", "linux64", "libpythonfmu-export.so"))
        with open("/proc/self/maps") as f:
            return any(inner in line for line in f)
    records = {}
    for label, directory in (("first", unzipped), ("second", str(extract(fmu)))):
        host = Host(md, directory, label)
        host.start()
        host.call("doStep", 0.0, 0.01)
        host.call("terminate")
        before = mapped(directory)
        host.slave.freeInstance()
        records[label] = dict(worst=max(s for _, s in host.statuses), before=before, after=mapped(directory))
    emit(dict(case="unload", **records))


def instance_calls(valid_state):
    """Every fmi2 function taking an instance, as (name, arguments after the instance),
    with arguments that are valid for a live instance (nvr 0 where values are read)."""
    vr = (c_uint * 1)(0)
    reals, ints = (c_double * 1)(), (c_int * 1)()
    strings = (c_char_p * 1)()
    out_state, size, status, real, integer = c_void_p(), c_size_t(), c_int(), c_double(), c_int()
    buf = (ctypes.c_char * 64)()
    return [
        ("fmi2SetDebugLogging", (c_int(0), c_size_t(0), None)),
        ("fmi2SetupExperiment", (c_int(0), c_double(0), c_double(0), c_int(0), c_double(0))),
        ("fmi2EnterInitializationMode", ()), ("fmi2ExitInitializationMode", ()),
        ("fmi2Terminate", ()), ("fmi2Reset", ()),
        ("fmi2GetReal", (vr, c_size_t(1), reals)), ("fmi2GetInteger", (vr, c_size_t(1), ints)),
        ("fmi2GetBoolean", (vr, c_size_t(1), ints)), ("fmi2GetString", (vr, c_size_t(1), strings)),
        ("fmi2SetReal", (vr, c_size_t(1), reals)), ("fmi2SetInteger", (vr, c_size_t(1), ints)),
        ("fmi2SetBoolean", (vr, c_size_t(1), ints)), ("fmi2SetString", (vr, c_size_t(1), strings)),
        ("fmi2GetFMUstate", (byref(out_state),)), ("fmi2SetFMUstate", (valid_state,)),
        ("fmi2FreeFMUstate", (byref(c_void_p(valid_state.value)),)),
        ("fmi2SerializedFMUstateSize", (valid_state, byref(size))),
        ("fmi2SerializeFMUstate", (valid_state, buf, c_size_t(64))),
        ("fmi2DeSerializeFMUstate", (buf, c_size_t(64), byref(out_state))),
        ("fmi2GetDirectionalDerivative", (vr, c_size_t(1), vr, c_size_t(1), reals, reals)),
        ("fmi2SetRealInputDerivatives", (vr, c_size_t(1), ints, reals)),
        ("fmi2GetRealOutputDerivatives", (vr, c_size_t(1), ints, reals)),
        ("fmi2DoStep", (c_double(0), c_double(0.01), c_int(1))), ("fmi2CancelStep", ()),
        ("fmi2GetStatus", (c_int(0), byref(status))), ("fmi2GetRealStatus", (c_int(2), byref(real))),
        ("fmi2GetIntegerStatus", (c_int(0), byref(integer))), ("fmi2GetBooleanStatus", (c_int(3), byref(integer))),
        ("fmi2GetStringStatus", (c_int(1), byref(c_char_p()))),
    ]


def registry_cases(md, unzipped, other_fmu):
    """Instance pointers the shim did not hand out (garbage, freed, another FMU's) for
    every function taking one, and FMU states not handed out for the instance
    (garbage, freed, another instance's): fmi2Error with a log line, nothing touched;
    the valid instance steps on after each call."""
    host = Host(md, unzipped, "valid")
    host.start()
    dll, c = host.slave.dll, host.slave.component
    other_md = read_model_description(other_fmu)
    other = Host(other_md, extract(other_fmu), "other_fmu")
    other.start()
    freed_host = Host(md, unzipped, "freed")
    freed = freed_host.slave.component
    dll.fmi2FreeInstance(c_void_p(freed))
    heap = ctypes.create_string_buffer(b"\xab" * 4096)      # readable memory that is no instance
    state = c_void_p()
    assert dll.fmi2GetFMUstate(c_void_p(c), byref(state)) == 0
    instances = {"garbage": c_void_p(GARBAGE), "heap": cast(heap, c_void_p), "freed": c_void_p(freed),
                 "other_fmu": c_void_p(other.slave.component)}
    t = 0.0
    for label, bad in instances.items():
        for name, args in instance_calls(state) + [("fmi2FreeInstance", ())]:
            host.messages.clear()
            result = getattr(dll, name)(bad, *args)
            status = None if name == "fmi2FreeInstance" else result
            step = dll.fmi2DoStep(c_void_p(c), c_double(t), c_double(0.01), c_int(1))
            t += 0.01
            emit(dict(case=f"instance:{label}:{name}", status=status, step=step,
                      log=[m for _, m in host.messages]))
    # FMU states: the second instance's, freed ones, garbage, as input or (get) on entry
    twin = Host(md, unzipped, "twin")
    twin.start()
    twin_state = c_void_p()
    assert dll.fmi2GetFMUstate(c_void_p(twin.slave.component), byref(twin_state)) == 0
    gone = c_void_p()
    assert dll.fmi2GetFMUstate(c_void_p(c), byref(gone)) == 0
    gone_value = gone.value
    assert dll.fmi2FreeFMUstate(c_void_p(c), byref(gone)) == 0 and gone.value is None
    states = {"garbage": c_void_p(GARBAGE), "heap": cast(heap, c_void_p), "freed": c_void_p(gone_value),
              "other_instance": twin_state}
    for label, bad in states.items():
        size, buf = c_size_t(), (ctypes.c_char * 64)()
        calls = {"fmi2SetFMUstate": (bad,), "fmi2FreeFMUstate": (byref(c_void_p(bad.value)),),
                 "fmi2SerializedFMUstateSize": (bad, byref(size)),
                 "fmi2SerializeFMUstate": (bad, buf, c_size_t(64)),
                 "fmi2GetFMUstate": (byref(c_void_p(bad.value)),)}
        for name, args in calls.items():
            host.messages.clear()
            status = getattr(dll, name)(c_void_p(c), *args)
            step = dll.fmi2DoStep(c_void_p(c), c_double(t), c_double(0.01), c_int(1))
            t += 0.01
            emit(dict(case=f"state:{label}:{name}", status=status, step=step, log=[m for _, m in host.messages]))
    # the valid states still work: overwrite in place, serialize, deserialize (registered), free
    t_saved = t
    handle = state.value
    overwrite = dll.fmi2GetFMUstate(c_void_p(c), byref(state))
    size = c_size_t()
    sized = dll.fmi2SerializedFMUstateSize(c_void_p(c), state, byref(size))
    blob = (ctypes.c_char * size.value)()
    serialized = dll.fmi2SerializeFMUstate(c_void_p(c), state, blob, size)
    copy = c_void_p()
    deserialized = dll.fmi2DeSerializeFMUstate(c_void_p(c), blob, size, byref(copy))
    for _ in range(3):
        dll.fmi2DoStep(c_void_p(c), c_double(t), c_double(0.01), c_int(0))
        t += 0.01
    restored = dll.fmi2SetFMUstate(c_void_p(c), copy)
    step_from_saved = dll.fmi2DoStep(c_void_p(c), c_double(t_saved), c_double(0.01), c_int(0))
    freed_copy = dll.fmi2FreeFMUstate(c_void_p(c), byref(copy))
    host.messages.clear()
    again = dll.fmi2FreeFMUstate(c_void_p(c), byref(c_void_p(copy.value or 0)))   # NULL now: ignored
    emit(dict(case="state:valid", same_handle=state.value == handle,
              statuses=[overwrite, sized, serialized, deserialized, restored, step_from_saved, freed_copy, again],
              copy_after_free=copy.value))
    # a double fmi2FreeInstance of the second instance (its state freed with it)
    twin_c = twin.slave.component
    dll.fmi2FreeInstance(c_void_p(twin_c))
    host.messages.clear()
    dll.fmi2FreeInstance(c_void_p(twin_c))
    emit(dict(case="double_free", log=[m for _, m in host.messages],
              step=dll.fmi2DoStep(c_void_p(c), c_double(t_saved + 0.01), c_double(0.01), c_int(1))))
    out = host.outputs()
    other_step = other.call("doStep", 0.0, 0.01)[0]
    emit(dict(case="after_all", finite=all(math.isfinite(x) for x in out), other_step=other_step))


def main(argv):
    suite, fmu = argv[1], argv[2]
    md = read_model_description(fmu)
    unzipped = extract(fmu)
    suites = {"guid": guid_cases, "pointers": pointer_cases, "fatal": fatal_cases, "unload": unload_cases,
              "registry": registry_cases}
    suites[suite](md, unzipped, *([fmu] if suite == "unload" else argv[3:]))
    emit({"case": "done"})
    return 0


if __name__ == "__main__":
    status = main(sys.argv)
    sys.stdout.flush()
    os._exit(status)       # as hostile_driver.py: skip pythonfmu's exit-time destructor
