"""crane_build.c: CraneModel.__init__ in C against the struct NativeStepper fills.

The Python model is the reference: for the default parameters and 240 random valid
sets (both support modes, every drive mode, hoist modes 0/1/2, lift cases 1-4), every
field of the C-built struct crane_model equals the one native.NativeStepper fills from
a CraneModel, read field by field through the same ctypes twin (native._CraneModel),
and so do the arrays its pointers reach: p and W to the bit, M_chassis within 1e-15 of
its largest entry (numpy sums J^T diag(m) J in BLAS's order, with FMA; C row by row).
The library is compiled once per session (tests/native_objects.py) from the sources (crane_build.c, crane_params.c,
crane_format.c and the native library's sources), and one driver runs under valgrind.
"""
import ctypes
import itertools
import math
import random
import struct
import subprocess
import sys

import numpy as np
import pytest

from native_objects import native_library
from tools import need_tool
from truck_crane import native, native_build
from truck_crane.model import CraneModel
from truck_crane.parameters import PARAMETERS, ParameterError, resolve_parameters

SRC = native_build.PACKAGE_DIR / "native_src"
NAMES = list(PARAMETERS)
NQ, NGEN, NP = 18, 15, 49
#: lengths of the arrays the struct's pointers reach
ARRAYS = {"p": NP, "W": NGEN * NGEN, "M_chassis": NQ * NQ, "C_modal": NQ * NQ}
M_CHASSIS_RTOL = 1e-15
#: from parameters.total_mass, a sum(): left to right up to Python 3.11 (as the C),
#: compensated (Neumaier) from 3.12 on, where these may differ in the last bit
SUM_FIELDS = ("weight", "weight_self")
STRICT = ["-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC", "-ffp-contract=off", "-fno-fast-math"]


def sources():
    own = [SRC / n for n in ("crane_build.c", "crane_params.c", "crane_format.c")]
    return list(dict.fromkeys([*native_build.SOURCES, *own]))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    # the session's one compile of the crane's C (tests/native_objects.py), STRICT's flags
    built = native_library(tmp_path_factory.getbasetemp())
    assert set(sources()) <= set(native_build.STANDALONE_SOURCES)
    return built.folder, built.lib


@pytest.fixture(scope="module")
def lib(built):
    lib = ctypes.CDLL(str(built[1]))
    lib.crane_model_new.restype = ctypes.c_void_p
    lib.crane_model_new.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.crane_model_free.argtypes = [ctypes.c_void_p]
    lib.crane_model_rebind.argtypes = [ctypes.c_void_p]
    lib.crane_model_store_size.restype = ctypes.c_int
    lib.crane_model_size.restype = ctypes.c_int
    return lib


def store_twin(model_twin):
    """ctypes twin of crane_model_store (crane_build.h)."""
    class Store(ctypes.Structure):
        _fields_ = [("m", model_twin), ("p", ctypes.c_double * NP), ("W", ctypes.c_double * (NGEN * NGEN)),
                    ("M_chassis", ctypes.c_double * (NQ * NQ)), ("C_modal", ctypes.c_double * (NQ * NQ)),
                    ("par", ctypes.c_void_p), ("n_kin_slack", ctypes.c_int), ("n_free_slack", ctypes.c_int),
                    ("kin_slack", ctypes.c_int * NQ), ("free_slack", ctypes.c_int * NQ)]
    return Store


STORE = store_twin(native._CraneModel)


def test_twins_match_the_library(lib):
    assert lib.crane_model_size() == ctypes.sizeof(native._CraneModel)
    assert lib.crane_model_store_size() == ctypes.sizeof(STORE)


def par_array(values):
    return (ctypes.c_double * len(NAMES))(*[float(values[n]) for n in NAMES])


def build_c(lib, values):
    msg = ctypes.create_string_buffer(1024)
    ptr = lib.crane_model_new(par_array(values), msg, len(msg))
    return ptr, msg.value.decode()


def bits(x: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def array_at(address, n):
    return np.ctypeslib.as_array((ctypes.c_double * n).from_address(address)).copy()


class Worst:
    """Largest deviations seen (reported with -s)."""
    m_chassis = 0.0
    m_chassis_entries_differing = 0
    m_chassis_entry = 0.0          # largest |a - b| / |b| of an entry
    cases = 0


def compare(lib, overrides):
    """The C store against NativeStepper's struct for one parameter set."""
    model = CraneModel(overrides, backend="native")
    stepper = native.NativeStepper(model)
    ref = stepper._c
    ptr, msg = build_c(lib, model.par)
    assert ptr, msg
    try:
        s = STORE.from_address(ptr)
        c = type(ref).from_address(ptr)          # the store's struct through the same twin
        for name, ctype in type(ref)._fields_:
            got, want = getattr(c, name), getattr(ref, name)
            if ctype is ctypes.c_void_p:
                assert name in ARRAYS, f"pointer field {name}: no known length"
                own = getattr(STORE, name).offset + ptr
                assert got == own, f"{name} does not point into the store"
                a, b = array_at(got, ARRAYS[name]), array_at(want, ARRAYS[name])
                if name == "M_chassis":
                    scale = np.abs(b).max()
                    dev = np.abs(a - b).max() / scale
                    Worst.m_chassis = max(Worst.m_chassis, dev)
                    Worst.m_chassis_entries_differing += int(np.count_nonzero(a != b))
                    nz = b != 0
                    Worst.m_chassis_entry = max(Worst.m_chassis_entry,
                                                float((np.abs(a - b)[nz] / np.abs(b[nz])).max()))
                    assert np.array_equal(a == 0, b == 0)      # the same zero pattern
                    assert dev <= M_CHASSIS_RTOL, f"M_chassis deviates {dev:.3g} of its largest entry"
                else:
                    assert a.view(np.uint64).tolist() == b.view(np.uint64).tolist(), name
            elif isinstance(want, ctypes.Array):
                g, w = list(got), list(want)
                if ctype._type_ is ctypes.c_double:
                    assert list(map(bits, g)) == list(map(bits, w)), (name, g, w)
                else:
                    assert g == w, (name, g, w)
            elif isinstance(want, float) and name in SUM_FIELDS and sys.version_info >= (3, 12):
                assert got == pytest.approx(want, rel=1e-15, abs=0), (name, got, want)
            elif isinstance(want, float):
                assert bits(got) == bits(want), (name, got, want)
            else:
                assert got == want, (name, got, want)
        assert not np.any(np.array(s.C_modal))
        # the resolved parameters and CraneModel.drives_slack
        par = array_at(s.par, len(NAMES))
        assert par.tolist() == [float(model.par[n]) for n in NAMES]
        assert list(s.kin_slack)[:s.n_kin_slack] == model.drives_slack.kinematic.tolist()
        assert list(s.free_slack)[:s.n_free_slack] == model.drives_slack.free.tolist()
        Worst.cases += 1
    finally:
        lib.crane_model_free(ptr)


def draw(rng, p):
    lo, hi = float(p.min), float(p.max)
    if lo > 0 and hi / lo > 100:
        return math.exp(rng.uniform(math.log(lo), math.log(hi)))
    return rng.uniform(lo, hi)


def random_valid_set(rng, support, hoist, lift):
    """Every Real parameter drawn within its range, the ones with dependent ranges
    within those (so that few sets are refused), the modes as given or random."""
    v = {n: draw(rng, p) for n, p in PARAMETERS.items() if p.type == "Real"}
    lmin = v["boom.length_min"] = rng.uniform(2.0, 30.0)
    if lmin - 0.3 >= 0.5:
        v["boom.section_length"] = rng.uniform(0.5, min(30.0, lmin - 0.3))
    lmax = v["boom.length_max"] = rng.uniform(lmin, min(60.0, lmin + 2 * v["boom.section_length"]))
    v["boom.length_start"] = rng.uniform(lmin, lmax)
    amin = v["boom.angle_min"] = rng.uniform(-0.5, 1.5)
    amax = v["boom.angle_max"] = rng.uniform(max(0.0, amin), 1.6)
    v["luff.angle_start"] = rng.uniform(amin, amax)
    w = (v["load.mass"] + v["load.hook_mass"]) * v["environment.gravity"]
    v["load.initial_rope_force"] = rng.uniform(0.0, min(1e6, w))
    v.update({"support.mode": support, "hoist.mode": hoist, "load.lift_case": lift,
              "hoist.falls": rng.randint(1, 16)})
    for key in ("slew.mode", "luff.mode", "telescope.mode", "travel.mode"):
        v[key] = rng.randint(0, 1)
    return v


def fmu_like(values):
    """The values as the pythonfmu FMU hands them to resolve_parameters: an Integer
    parameter's whole number as int."""
    return {k: int(v) if PARAMETERS[k].type == "Integer" and math.isfinite(v) and v == int(v) else v
            for k, v in values.items()}


def refused(values):
    try:
        resolve_parameters(values)
    except ParameterError:
        return True
    return False


def test_default_parameters(lib):
    compare(lib, None)


def test_random_parameter_sets(lib):
    rng = random.Random(2024)
    combos = [(s, h, c) for s, h, c in itertools.product((0, 1), (0, 1, 2), (1, 2, 3, 4))
              if not (h == 0 and c in (2, 3))]         # resolve_parameters refuses these
    seen, skipped, compared = set(), 0, 0
    while compared < 240:
        support, hoist, lift = combos[compared % len(combos)]
        values = random_valid_set(rng, support, hoist, lift)
        if refused(values):
            skipped += 1
            continue
        compare(lib, values)
        compared += 1
        seen.add((support, hoist, lift, *(values[k] for k in ("slew.mode", "luff.mode",
                                                            "telescope.mode", "travel.mode"))))
    assert {t[:3] for t in seen} == set(combos)
    for k in range(3, 7):
        assert {t[k] for t in seen} == {0, 1}
    assert skipped < 240
    print(f"\n{compared} random sets compared ({skipped} refused by resolve_parameters and skipped); "
          f"M_chassis worst {Worst.m_chassis:.3g} of its largest entry "
          f"({Worst.m_chassis_entry:.3g} of the entry itself), "
          f"{Worst.m_chassis_entries_differing} entries not bit-identical over {Worst.cases} cases")


def test_bad_parameters_give_no_model_and_the_python_message(lib):
    rng = random.Random(7)
    cases = [{"load.mass": -5.0}, {"support.mode": 0.5}, {"hoist.falls": math.nan},
             {"boom.EI_vertical": math.inf}, {"hoist.mode": 0, "load.lift_case": 2},
             {"load.lift_case": 2, "load.initial_rope_force": 1e6}, {"boom.length_start": 30.0}]
    for p in rng.sample(list(PARAMETERS.values()), 20):
        cases.append({p.name: float(p.max) + rng.uniform(1e-3, 10.0) * max(abs(float(p.max)), 1.0)})
    for over in cases:
        values = {n: p.value for n, p in PARAMETERS.items()}
        values.update(over)
        with pytest.raises(ParameterError) as exc:
            resolve_parameters(fmu_like(over))
        ptr, msg = build_c(lib, values)
        assert not ptr
        assert msg == str(exc.value)
    assert not lib.crane_model_new(None, None, 0)
    buf = ctypes.create_string_buffer(b"\xff" * 8)
    assert not lib.crane_model_new(None, buf, 8) and b"\0" in buf.raw
    lib.crane_model_free(None)
    lib.crane_model_rebind(None)


def test_rebind_after_a_copy(lib):
    ptr, msg = build_c(lib, {n: p.value for n, p in PARAMETERS.items()})
    assert ptr, msg
    try:
        size = lib.crane_model_store_size()
        copy = ctypes.create_string_buffer(size)
        ctypes.memmove(copy, ptr, size)
        lib.crane_model_rebind(copy)
        c = STORE.from_buffer(copy)
        base = ctypes.addressof(copy)
        for name in ARRAYS:
            assert getattr(c.m, name) == base + getattr(STORE, name).offset
            assert array_at(getattr(c.m, name), ARRAYS[name]).tolist() == \
                   array_at(ptr + getattr(STORE, name).offset, ARRAYS[name]).tolist()
    finally:
        lib.crane_model_free(ptr)


DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "crane_build.h"

/* argv[1]: raw doubles, crane_param_count() per set; each set: build, copy and rebind,
 * one right-hand side through the copy, free; prints "ok" or the message per set. */
int main(int argc, char **argv)
{
    const int n = crane_param_count();
    double *par = malloc(sizeof(double) * (size_t)n);
    FILE *f;
    char msg[1024], tiny[4];
    if (argc != 2 || par == NULL || (f = fopen(argv[1], "rb")) == NULL)
        return 2;
    while (fread(par, sizeof(double), (size_t)n, f) == (size_t)n) {
        crane_model_store *s = crane_model_new(par, msg, sizeof msg);
        if (s == NULL) {
            if (crane_model_new(par, tiny, sizeof tiny) != NULL || crane_model_new(par, NULL, 0) != NULL)
                return 3;
            printf("%s\n", msg);
            continue;
        }
        {
            crane_model_store *c = malloc((size_t)crane_model_store_size());
            double x[CRANE_NX] = {0}, u[CRANE_NU] = {0}, xdot[CRANE_NX];
            if (c == NULL)
                return 2;
            memcpy(c, s, sizeof *s);
            crane_model_rebind(c);
            x[12] = s->par[crane_param_index("luff.angle_start")];
            x[13] = x[CRANE_I_LU] = s->par[crane_param_index("hoist.rope_length_start")];
            x[15] = s->par[crane_param_index("boom.length_start")];
            crane_rhs(&c->m, x, u, xdot);
            printf("ok %.17g %.17g\n", c->m.lead_ref, xdot[CRANE_NQ + 12]);
            free(c);
        }
        crane_model_free(s);
    }
    fclose(f);
    free(par);
    return 0;
}
"""


def test_under_valgrind(built, tmp_path):
    valgrind = need_tool("valgrind", why="memcheck of the C model")
    d, lib_path = built
    driver = tmp_path / "driver.c"
    driver.write_text(DRIVER)
    exe = tmp_path / "driver"
    subprocess.run([need_tool("gcc"), "-g", *STRICT, "-I", str(SRC), str(driver), "-o", str(exe),
                    str(lib_path), f"-Wl,-rpath,{d}", "-lm"], check=True)
    rng = random.Random(3)
    sets = [{n: p.value for n, p in PARAMETERS.items()}]
    sets += [random_valid_set(rng, s, h, 1) for s, h in ((1, 0), (0, 1), (1, 2))]
    bad = dict(sets[0], **{"hoist.mode": 0, "load.lift_case": 3})
    sets += [bad, dict(sets[0], **{"load.mass": math.nan})]
    data = tmp_path / "sets.bin"
    data.write_bytes(b"".join(np.array([float(v[n]) for n in NAMES]).tobytes() for v in sets))
    res = subprocess.run([valgrind, "--tool=memcheck", "--error-exitcode=1", "--leak-check=full",
                          "--errors-for-leak-kinds=definite,indirect", "-q", str(exe), str(data)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    lines = res.stdout.splitlines()
    assert len(lines) == len(sets)
    for v, line in zip(sets, lines):
        if refused(v):
            with pytest.raises(ParameterError) as exc:
                resolve_parameters(fmu_like(v))
            assert line == str(exc.value)
        else:
            model = CraneModel(v, backend="native")
            ok, lead_ref, _ = line.split()
            assert ok == "ok" and float(lead_ref) == model.lead_ref
    print(f"\nvalgrind memcheck: {len(sets)} sets, no errors, no leaks", file=sys.stderr)
