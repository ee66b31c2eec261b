"""crane_params.c: the generated parameter table and resolve_parameters' checks in C.

The Python model is the reference: the table must be what
truck_crane.derivation.params_table generates from data/ad16.toml now, and for any
parameter set crane_params_check must accept what resolve_parameters accepts and refuse
the rest with str(ParameterError), byte for byte. Values go in as the pythonfmu
TruckCrane FMU hands them to resolve_parameters (crane_fmi.slave_base.parameter_values:
Integer parameters as int, Real as float); the FMU's own log line is compared too.
"""
import ctypes
import math
import random
import subprocess

import pytest

from truck_crane import native_build
from truck_crane.derivation import params_table
from truck_crane.parameters import PARAMETERS, ParameterError, resolve_parameters

SRC = native_build.PACKAGE_DIR / "native_src"
NAMES = list(PARAMETERS)
MSG_SIZE = 1024


def test_generated_table_is_current():
    assert params_table.generate() == params_table.TARGET.read_text(), \
        "run: python -m truck_crane.derivation.params_table"


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    path = tmp_path_factory.mktemp("params") / "libcrane_params.so"
    subprocess.run(["gcc", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared",
                    "-Wl,--no-undefined", "-I", str(SRC), "-o", str(path),
                    str(SRC / "crane_params.c"), str(SRC / "crane_format.c"), "-lm"], check=True)
    lib = ctypes.CDLL(str(path))
    lib.crane_param_count.restype = ctypes.c_int
    lib.crane_param_index.restype = ctypes.c_int
    lib.crane_param_index.argtypes = [ctypes.c_char_p]
    lib.crane_params_check.restype = ctypes.c_int
    lib.crane_params_check.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.crane_param_table.restype = ctypes.POINTER(ParamInfo)
    return lib


class ParamInfo(ctypes.Structure):
    """ctypes twin of crane_param_info (crane_build.h)."""
    _fields_ = [("name", ctypes.c_char_p), ("value", ctypes.c_double), ("min", ctypes.c_double),
                ("max", ctypes.c_double), ("is_integer", ctypes.c_int)]


def as_fmu_value(name, value):
    """The value as the FMU passes it: an Integer parameter's whole number as int."""
    if PARAMETERS[name].type == "Integer" and math.isfinite(value) and value == math.floor(value):
        return int(value)
    return float(value)


def python_outcome(overrides):
    try:
        resolve_parameters(overrides)
    except ParameterError as exc:
        return str(exc)
    return None


def c_outcome(lib, overrides, size=MSG_SIZE):
    values = {n: p.value for n, p in PARAMETERS.items()}
    values.update(overrides)
    par = (ctypes.c_double * len(NAMES))(*[float(values[n]) for n in NAMES])
    msg = ctypes.create_string_buffer(b"\xff" * size)
    rc = lib.crane_params_check(par, msg, size)
    assert rc in (0, 1)
    assert b"\0" in msg.raw
    return None if rc == 0 else msg.value.decode()


def test_table_rows_are_the_parameters(lib):
    assert lib.crane_param_count() == len(PARAMETERS) == params_table.generate().count('{"')
    rows = lib.crane_param_table()
    for i, p in enumerate(PARAMETERS.values()):
        r = rows[i]
        assert (r.name.decode(), r.value, r.min, r.max, r.is_integer) == \
               (p.name, float(p.value), float(p.min), float(p.max), int(p.type == "Integer"))
        assert lib.crane_param_index(p.name.encode()) == i
    assert lib.crane_param_index(b"load.mas") == -1
    assert lib.crane_param_index(b"") == -1
    assert lib.crane_param_index(None) == -1


def test_index_constants_follow_the_table():
    text = params_table.TARGET.read_text()
    for i, name in enumerate(NAMES):
        assert f"CRANE_PAR_{name.replace('.', '_')} = {i}," in text


def test_defaults_pass_and_argument_checks(lib):
    assert c_outcome(lib, {}) is None
    assert lib.crane_params_check(None, None, 0) == 1
    msg = ctypes.create_string_buffer(64)
    assert lib.crane_params_check(None, msg, 64) == 1 and msg.value
    par = (ctypes.c_double * len(NAMES))(*[float(p.value) for p in PARAMETERS.values()])
    assert lib.crane_params_check(par, None, 0) == 0
    par[NAMES.index("load.mass")] = -5.0
    assert lib.crane_params_check(par, None, 0) == 1          # no message buffer: still refused


def test_long_message_is_truncated_with_a_nul(lib):
    full = c_outcome(lib, {"load.mass": -5.0})
    assert full == python_outcome({"load.mass": -5.0})
    for size in (1, 2, 17, len(full), len(full) + 1):
        got = c_outcome(lib, {"load.mass": -5.0}, size)
        assert got == full[:size - 1]


def bad_values(rng, p):
    """Values of parameter p that resolve_parameters refuses (or, at the bounds, takes)."""
    lo, hi = float(p.min), float(p.max)
    span = max(hi - lo, 1.0)
    out = [lo, hi, math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf),
           lo - rng.uniform(0, 1) * span, hi + rng.uniform(0, 1) * span,
           lo - 10.0 ** rng.uniform(-8, 8), hi + 10.0 ** rng.uniform(-8, 8),
           math.nan, math.inf, -math.inf, -1e300, 1e300]
    if p.type == "Integer":
        out += [lo - 1, hi + 1, hi + 1000, lo + 0.5, rng.uniform(lo, hi) + 0.25, -0.0, 2.0 ** 31, -2.0 ** 53]
    return out


def test_each_bad_value_gives_the_python_message(lib):
    rng = random.Random(22)
    cases = 0
    kinds = set()
    for p in PARAMETERS.values():
        for value in bad_values(rng, p):
            # C gets the double (-0.0 too), Python what the FMU makes of it
            expected = python_outcome({p.name: as_fmu_value(p.name, value)})
            assert c_outcome(lib, {p.name: value}) == expected, (p.name, value)
            cases += 1
            if expected:
                kinds.add(expected.split(" is ", 1)[1][:20])
    assert cases >= 1600
    assert {"outside the allowed ", "not an integer"} <= kinds


def consistency_cases(rng):
    """Sets that break each rule of _check_consistency (and some that just meet it)."""
    lmin = rng.uniform(2.0, 30.0)
    sec = rng.uniform(0.5, 30.0)
    yield {"boom.length_min": lmin, "boom.section_length": sec,
           "boom.length_max": lmin + 2 * sec + rng.uniform(1e-9, 5.0)}
    yield {"boom.length_min": lmin, "boom.length_max": rng.uniform(2.0, lmin)}
    yield {"boom.length_start": rng.choice([rng.uniform(2.0, 8.0), rng.uniform(18.0, 60.0)])}
    yield {"boom.length_start": math.nextafter(18.0, math.inf)}
    yield {"boom.length_start": 18.0}
    yield {"luff.angle_start": rng.choice([rng.uniform(-0.5, 0.0), rng.uniform(1.309, 1.6)])}
    yield {"boom.angle_min": rng.uniform(0.9, 1.5)}
    yield {"boom.angle_max": rng.uniform(0.0, 0.8)}
    yield {"boom.length_min": rng.uniform(2.0, 6.2), "boom.length_start": 4.0, "boom.length_max": 16.0}
    yield {"boom.section_length": 7.7, "boom.length_max": 18.0}
    yield {"boom.section_length": math.nextafter(7.7, math.inf), "boom.length_max": 18.0}
    yield {"hoist.mode": 0, "load.lift_case": rng.choice([1, 2, 3, 4])}
    yield {"hoist.mode": rng.choice([1, 2]), "load.lift_case": 2,
           "load.initial_rope_force": rng.uniform(0.0, 1e6)}
    yield {"hoist.mode": 2, "load.lift_case": 2, "load.mass": 0.0, "load.hook_mass": 1.0,
           "environment.gravity": 9.81, "load.initial_rope_force": 9.81}
    yield {"hoist.mode": 2, "load.lift_case": 2, "load.mass": 0.0, "load.hook_mass": 1.0,
           "environment.gravity": 9.81, "load.initial_rope_force": math.nextafter(9.81, math.inf)}
    yield {"support.mode": 1, "travel.mode": rng.choice([0, 1])}


def random_set(rng):
    """Every parameter drawn within its own range (log-uniform over wide positive
    ranges); most such sets break a consistency rule somewhere."""
    out = {}
    for p in PARAMETERS.values():
        lo, hi = float(p.min), float(p.max)
        if p.type == "Integer":
            out[p.name] = rng.randint(int(lo), int(hi))
        elif lo > 0 and hi / lo > 100:
            out[p.name] = math.exp(rng.uniform(math.log(lo), math.log(hi)))
        else:
            out[p.name] = rng.uniform(lo, hi)
    return out


def test_consistency_rules_and_random_sets_give_the_python_outcome(lib):
    rng = random.Random(2222)
    seen = {}
    n = 0
    for _ in range(40):
        for over in consistency_cases(rng):
            over = {k: as_fmu_value(k, v) for k, v in over.items()}
            expected = python_outcome(over)
            assert c_outcome(lib, over) == expected, over
            seen[expected and expected.split(" = ")[0]] = True
            n += 1
    for _ in range(3000):
        over = random_set(rng)
        expected = python_outcome(over)
        assert c_outcome(lib, over) == expected, over
        seen[expected and expected.split(" = ")[0]] = True
        n += 1
    # every rule of _check_consistency that the table's own ranges leave reachable
    # (hoist.rope_length_start's [0.5, 100] and travel.mode's {0, 1} on tyres are the
    # table's ranges already: both checks are unreachable in Python and in C)
    for name in ("boom.length_max", "boom.length_start", "luff.angle_start", "boom.section_length",
                 "load.lift_case", "load.initial_rope_force"):
        assert f"parameter {name}" in seen, name
    assert None in seen
    assert n == 40 * 16 + 3000


@pytest.fixture(scope="module")
def fmu_slave_class():
    from crane_fmi.slaves.truck_crane_slave import TruckCrane
    from crane_fmi.tables.truck_crane import TABLE
    return TruckCrane, TABLE


def fmu_message(fmu_slave_class, overrides):
    """The error the pythonfmu TruckCrane slave logs at exitInitializationMode."""
    cls, table = fmu_slave_class
    s = cls(instance_name="crane")
    s.enter_initialization_mode()
    for name, value in overrides.items():
        vr = table.value_reference(name)
        if PARAMETERS[name].type == "Integer":
            s.set_integer([vr], [value])
        else:
            s.set_real([vr], [value])
    s.exit_initialization_mode()
    errors = [m.msg for m in s.log_queue if int(m.status) == 3]
    return errors[0] if errors else None


def test_the_fmu_logs_the_c_message(lib, fmu_slave_class):
    """fmi2SetReal / fmi2SetInteger then exitInitializationMode: the pythonfmu FMU's
    error line is '<instance>: ' and the C message (finite values only: the FMU refuses
    NaN and inf when they are set, before resolve_parameters sees them; whole numbers
    for Integer parameters)."""
    rng = random.Random(5)
    cases = [{"load.mass": -5.0}, {"support.mode": 2}, {"hoist.falls": 0}, {"hoist.falls": 17},
             {"boom.EI_vertical": 5.0}, {"hoist.mode": 0, "load.lift_case": 3},
             {"load.lift_case": 2, "load.initial_rope_force": 1e6},
             {"boom.length_max": 30.0}, {"luff.angle_start": 1.5}, {"boom.section_length": 7.9,
                                                                    "boom.length_max": 18.0}]
    for p in rng.sample(list(PARAMETERS.values()), 25):
        # fmi2SetInteger carries whole numbers only
        value = rng.choice([v for v in bad_values(rng, p) if math.isfinite(v) and abs(v) < 2 ** 31
                            and (p.type == "Real" or v == math.floor(v))])
        cases.append({p.name: as_fmu_value(p.name, value)})
    refused = 0
    for over in cases:
        c = c_outcome(lib, over)
        assert c == python_outcome(over), over
        logged = fmu_message(fmu_slave_class, over)
        assert logged == (None if c is None else f"crane: {c}"), over
        refused += c is not None
    assert refused >= 20
