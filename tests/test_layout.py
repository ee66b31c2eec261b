"""The data layout written once (truck_crane/layout.py) and the step's checks in C.

The C structs and output index are generated from the description, the ctypes twins and
the fill built from it; these tests compile the generated headers into a small C
program (under AddressSanitizer and UBSan) and compare what C sees with what Python
sees, field by field and output by output, and compare ``crane_check_step`` with the
Python slave's own ``do_step`` checks.
"""
from __future__ import annotations

import ctypes
import math
import subprocess
from types import SimpleNamespace

import numpy as np
import pytest

from tools import need_tool
from truck_crane import layout, native
from truck_crane.derivation import layout_headers
from truck_crane.model import CraneModel
from truck_crane.signals import OUTPUT_INDEX, OUTPUTS, families, identifier
from truck_crane.simulator import CraneSimulator

SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")


# ---- the ABI tag -------------------------------------------------------------------
def swapped(struct_name: str, a: str, b: str) -> dict:
    entries = list(layout.STRUCTS[struct_name])
    names = [getattr(e, "name", None) for e in entries]
    i, j = names.index(a), names.index(b)
    assert entries[i].ctype == entries[j].ctype and entries[i].length == entries[j].length
    entries[i], entries[j] = entries[j], entries[i]
    return {**layout.STRUCTS, struct_name: tuple(entries)}


@pytest.mark.parametrize("struct_name, a, b", [("crane_model", "k_sup", "c_sup"),
                                               ("crane_model", "slew_mode", "luff_mode"),
                                               ("crane_model", "lo", "hi"),
                                               ("crane_diag", "V", "T"),
                                               ("crane_advance_info", "reuse_x", "reuse_xdot")])
def test_swapping_two_fields_of_one_type_changes_the_abi_tag(struct_name, a, b):
    changed = swapped(struct_name, a, b)
    assert sum(map(ctypes.sizeof, (layout.structure(n) for n in layout.STRUCTS))) > 0
    assert layout.abi_text(changed) != layout.abi_text()
    assert layout.abi_tag(changed) != layout.ABI_TAG


def test_the_abi_tag_follows_the_outputs_and_the_tolerance(monkeypatch):
    import truck_crane.layout as L
    reordered = (OUTPUTS[1], OUTPUTS[0]) + OUTPUTS[2:]
    monkeypatch.setattr(L, "OUTPUTS", reordered)
    assert L.abi_tag() != L.ABI_TAG
    monkeypatch.setattr(L, "OUTPUTS", OUTPUTS)
    monkeypatch.setattr(L, "STEP_TIME_TOLERANCE", 2e-9)
    assert L.abi_tag() != L.ABI_TAG


def test_a_library_with_another_abi_tag_is_not_used(monkeypatch, caplog):
    model = CraneModel(backend="native")
    assert native.NativeStepper.for_model(model) is not None
    monkeypatch.setattr(layout, "ABI_TAG", layout.ABI_TAG ^ 1)
    with pytest.raises(OSError, match="ABI tag"):
        native.NativeStepper(model)
    assert native.NativeStepper.for_model(model) is None      # the simulator steps in Python


def test_the_library_reports_the_generated_tag():
    lib = native.load_native().library
    lib.crane_step_abi.restype = ctypes.c_int
    assert lib.crane_step_abi() == layout.ABI_TAG
    assert f"#define CRANE_STEP_ABI 0x{layout.ABI_TAG:08x}\n" in layout_headers.LAYOUT_H.read_text()


# ---- the description itself ---------------------------------------------------------
def test_every_crane_model_field_has_a_fill_and_names_are_unique():
    for name, struct in layout.STRUCTS.items():
        names = [f.name for f in layout.fields(struct)]
        assert len(names) == len(set(names)), name
        assert {f.ctype for f in layout.fields(struct)} <= {"double", "int", "const double *"}
    assert all(f.fill is not None for f in layout.fields(layout.CRANE_MODEL))
    assert not any(f.fill for n in ("crane_diag", "crane_advance_info") for f in layout.fields(layout.STRUCTS[n]))


@pytest.mark.parametrize("params", [{}, {"hoist.mode": 0}, {"support.mode": 1, "travel.mode": 1},
                                    {"slew.mode": 1, "luff.mode": 1, "telescope.mode": 1}])
def test_fill_model_writes_every_element(params):
    model = CraneModel(params, backend="python")
    c = native._CraneModel()
    ctypes.memset(ctypes.addressof(c), 0xA5, ctypes.sizeof(c))
    arrays = layout.fill_model(model, c)
    raw = bytes(memoryview(c).cast("B"))
    for f in layout.fields(layout.CRANE_MODEL):
        member = getattr(native._CraneModel, f.name)
        size = ctypes.sizeof(ctypes.c_int if f.ctype == "int" else ctypes.c_double)
        if f.ctype == "const double *":
            size = ctypes.sizeof(ctypes.c_void_p)
        for k in range(layout.length(f)):
            chunk = raw[member.offset + k * size:member.offset + (k + 1) * size]
            assert chunk != b"\xa5" * size, f"crane_model.{f.name}[{k}] not filled"
    # the pointers point at the arrays kept; p, W, M_chassis are copies, C_modal the model's
    assert c.C_modal == model.C_modal.ctypes.data
    for name in ("p", "W", "M_chassis"):
        np.testing.assert_array_equal(arrays[name], getattr(model, name))
        assert getattr(c, name) == arrays[name].ctypes.data != np.asarray(getattr(model, name)).ctypes.data
    assert [c.kin[i] for i in range(c.n_kin)] == list(model.drives.kinematic)
    assert [c.free_[i] for i in range(c.n_free)] == list(model.drives.free)


def test_a_non_contiguous_shared_array_is_refused():
    model = CraneModel(backend="python")
    model.C_modal = np.zeros((18, 36))[:, ::2]
    with pytest.raises(ValueError, match="C_modal"):
        layout.fill_model(model, native._CraneModel())


def test_python_output_constants_are_the_signal_order():
    from truck_crane.signals import OUT
    for k, s in enumerate(OUTPUTS):
        assert getattr(OUT, identifier(s.name)) == k == OUTPUT_INDEX[s.name]
    assert OUT.S_force == slice(OUTPUT_INDEX["S0.force"], OUTPUT_INDEX["S3.force"] + 1)
    assert OUT.q == slice(0, 18) and OUT.qd == slice(18, 36)
    assert set(families(OUTPUTS)) == {"q", "qd", "S_force", "S_lifted", "S_pressure"}


def test_crane_outputs_writes_every_output():
    sim = CraneSimulator(backend="native")
    sim.initialize()
    st = sim._stepper
    o = np.full(len(OUTPUTS), -7.25e300)
    st._outputs(st._cp, st.x.ctypes.data, st.u.ctypes.data, 0, o.ctypes.data)
    missing = [OUTPUTS[k].name for k in np.flatnonzero(o == -7.25e300)]
    assert not missing


# ---- C against Python: offsets, output indices, the step's checks -----------------------
def slave_verdict(t, t_last, h) -> int:
    """What crane_fmi.slave_base.TableSlave._do_step says of the step, as a check code."""
    from crane_fmi.slave_base import TableSlave
    errors = []
    stub = SimpleNamespace(failed=False, _terminated=False, _initialized=True, time=t_last,
                           report_error=errors.append, advance=lambda t, h: None,
                           step_results_finite=lambda: True)
    if TableSlave._do_step(stub, t, h):
        return native.CHECK.OK
    assert len(errors) == 1
    return native.CHECK.STEP_SIZE if "step size" in errors[0] else native.CHECK.TIME


def c_double(x: float) -> str:
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return x.hex()


TOL = layout.STEP_TIME_TOLERANCE
CASES = [(t_last + d, t_last, h)
         for t_last in (0.0, 1.0, 1e6, -3.5, math.nan, math.inf)
         for d in (0.0, 0.5 * TOL * max(1.0, abs(t_last)), -0.99 * TOL * max(1.0, abs(t_last)),
                   2.0 * TOL * max(1.0, abs(t_last)), -1.5 * TOL * max(1.0, abs(t_last)), math.nan)
         for h in (0.01, 0.0, -0.01, math.nan, math.inf, 5e-324)]
U_CASES = [([1.0, 2.0], None, None), ([1.0, math.nan], None, None), ([math.inf, 0.0], None, None),
           ([1.0, 2.0], [0.0, 0.0], [2.0, 2.0]), ([1.0, 2.5], [0.0, 0.0], [2.0, 2.0]),
           ([-0.1, 1.0], [0.0, 0.0], [2.0, 2.0]), ([], None, None)]


def driver_source() -> str:
    lines = ["#include <math.h>", "#include <stddef.h>", "#include <stdio.h>",
             '#include "crane_output_index.h"', '#include "crane_step.h"', "int main(void) {", "int bad;"]
    for name in layout.STRUCTS:
        for f in layout.fields(layout.STRUCTS[name]):
            lines.append(f'printf("offset {name} {f.name} %zu %zu\\n", offsetof({name}, {f.name}), '
                         f'sizeof(((const {name} *)0)->{f.name}));')
        lines.append(f'printf("size {name} %zu\\n", sizeof({name}));')
    for s in OUTPUTS:
        lines.append(f'printf("output {s.name} %d\\n", CRANE_OUT_{identifier(s.name)});')
    for fam, (_, n) in families(OUTPUTS).items():
        lines.append(f'printf("family {fam} %d %d %d\\n", CRANE_OUT_{fam}(0), CRANE_OUT_{fam}({n} - 1), '
                     f'CRANE_OUT_{fam}_N);')
    for k, (t, t_last, h) in enumerate(CASES):
        lines.append(f'printf("check {k} %d\\n", crane_check_step({c_double(t)}, {c_double(t_last)}, '
                     f'{c_double(h)}, 0, NULL, NULL, NULL, &bad));')
    for k, (u, lo, hi) in enumerate(U_CASES):
        arrays = [f"const double a{k}_{i}[] = {{{', '.join(map(c_double, v))}}};" for i, v in enumerate((u, lo, hi))
                  if v]
        names = [f"a{k}_{i}" if v else "NULL" for i, v in enumerate((u, lo, hi))]
        lines += ["{"] + arrays + [f'int r = crane_check_step(1.0, 1.0, 0.01, {len(u)}, {", ".join(names)}, &bad);',
                                   f'printf("inputs {k} %d %d\\n", r, bad);', "}"]
    lines += ['printf("argument missing %d\\n", crane_check_step(0.0, 0.0, 0.01, 3, NULL, NULL, NULL, &bad));',
              'printf("argument negative %d\\n", crane_check_step(0.0, 0.0, 0.01, -1, NULL, NULL, NULL, NULL));',
              "{ const double lower[1] = {0.0};",
              'printf("argument one_bound %d\\n", crane_check_step(0.0, 0.0, 0.01, 0, NULL, lower, NULL, NULL)); }',
              "return 0;", "}"]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def c_report(tmp_path_factory):
    """Output of the driver compiled against the generated headers with crane_checks.c."""
    cc = need_tool("gcc", "cc", why="builds the layout driver")
    d = tmp_path_factory.mktemp("layout_c")
    (d / "driver.c").write_text(driver_source())
    exe = d / "driver"
    src = layout_headers.NATIVE_SRC
    built = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O1", *SANITIZE, "-I", str(src),
                            str(d / "driver.c"), str(src / "crane_checks.c"), "-o", str(exe), "-lm"],
                           capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True)
    assert out.stderr == ""
    report = {}
    for line in out.stdout.splitlines():
        kind, key, *values = line.split(" ")
        if kind == "offset":                       # offset STRUCT FIELD offset size
            key = f"{key}.{values.pop(0)}"
        report[(kind, key)] = [int(v) for v in values]
    return report


def test_the_ctypes_twins_have_the_c_offsets_and_sizes(c_report):
    for name in layout.STRUCTS:
        twin = layout.structure(name)
        assert c_report[("size", name)] == [ctypes.sizeof(twin)]
        for f in layout.fields(layout.STRUCTS[name]):
            member = getattr(twin, f.name)
            assert c_report[("offset", f"{name}.{f.name}")] == [member.offset, member.size], f.name


def test_the_c_output_index_is_the_signal_order(c_report):
    for s in OUTPUTS:
        assert c_report[("output", s.name)] == [OUTPUT_INDEX[s.name]]
    for fam, (first, n) in families(OUTPUTS).items():
        assert c_report[("family", fam)] == [first, first + n - 1, n]


def test_crane_check_step_decides_as_the_python_slave(c_report):
    verdicts = {native.CHECK.OK: 0, native.CHECK.STEP_SIZE: 0, native.CHECK.TIME: 0}
    for k, (t, t_last, h) in enumerate(CASES):
        expected = slave_verdict(t, t_last, h)
        verdicts[expected] += 1
        assert c_report[("check", str(k))] == [expected], (t, t_last, h)
        assert native.check_step(t, t_last, h) == (expected, -1), (t, t_last, h)   # the library's
    assert min(verdicts.values()) >= 10          # every outcome is exercised


def test_crane_check_step_checks_the_inputs(c_report):
    got = [tuple(c_report[("inputs", str(k))]) for k in range(len(U_CASES))]
    assert got == [(native.CHECK.OK, -1), (native.CHECK.INPUT, 1), (native.CHECK.INPUT, 0),
                   (native.CHECK.OK, -1), (native.CHECK.INPUT, 1), (native.CHECK.INPUT, 0),
                   (native.CHECK.OK, -1)]
    assert [native.check_step(1.0, 1.0, 0.01, *case) for case in U_CASES] == got
    for what in ("missing", "negative", "one_bound"):
        assert c_report[("argument", what)] == [native.CHECK.ARGUMENT], what


def test_crane_advance_refuses_a_bad_step_size_and_names_a_bad_input():
    sim = CraneSimulator(backend="native")
    sim.initialize()
    st = sim._bind_native()
    x0 = st.x.copy()
    for h in (0.0, -0.01, math.nan, math.inf):
        assert st.advance(h, sim.sub_step, False) == native.ADVANCE_BAD_STEP
    st.u[3] = math.nan
    assert st.advance(0.01, sim.sub_step, False) == native.ADVANCE_BAD_INPUT and st.info.index == 3
    np.testing.assert_array_equal(st.x, x0)       # the state is kept
