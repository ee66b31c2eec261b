"""The standalone helper FMUs under hostile use: the suite's matrices (parameters x values,
life cycle, serialized states) on both flavours through fmpy in subprocesses, with the
same messages and the standard's statuses; NULL pointers, a printf-format logger,
fuzzed states and threads from a C host built with ASan and UBSan; numbers in
messages written as Python writes them."""
import json
import math
import os
import random
import struct
import subprocess
import sys
import zipfile

import pytest
from fmpy import read_model_description

from crane_standalone import builder
from standalone_fixtures import DRIVER, HELPERS, ROOT, compare_calls, effective_status, flavours, records  # noqa: F401,E501

FLAVOURS = ("pythonfmu", "standalone")


def drive_both(flavours, suite, name, tmp_path, *more):
    """{flavour: records} of one driver suite, both flavours side by side (a crash fails)."""
    procs = {}
    for f in FLAVOURS:
        extra = [str(flavours[f][m]) for m in more]
        procs[f] = subprocess.Popen([sys.executable, str(DRIVER), suite, str(flavours[f][name]), *extra],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    out = {}
    for f, proc in procs.items():
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"{f} {suite} driver crashed (rc {proc.returncode}): {stderr[-3000:]}"
        out[f] = records(stdout)
    assert [r["case"] for r in out["pythonfmu"]] == [r["case"] for r in out["standalone"]]
    return out


def statuses(record):
    return [c[1] for c in record["calls"]]


@pytest.mark.parametrize("name", HELPERS)
def test_every_parameter_at_and_beyond_its_range_gives_the_same_refusals(flavours, name, tmp_path):
    runs = drive_both(flavours, "parameters", name, tmp_path)
    mismatches = [m for p, s in zip(runs["pythonfmu"], runs["standalone"]) for m in compare_calls(p, s)]
    assert not mismatches, "\n".join(mismatches[:5])
    md = read_model_description(str(flavours["standalone"][name]))
    variables = {v.name: v for v in md.modelVariables}
    refused = 0
    for r in runs["standalone"]:
        parameter, label = r["case"].split("=")
        calls = {c[0]: c for c in r["calls"]}
        if label in ("min", "max"):
            assert calls["fmi2ExitInitializationMode"][1] in (0, 3)   # 3: an inconsistent set (rod >= bore ...)
            continue
        refused += 1
        exit_call, step = calls["fmi2ExitInitializationMode"], calls["fmi2DoStep"]
        if label in ("nan", "+inf", "-inf"):   # refused when set: kept the previous value
            set_call = next(c for c in r["calls"] if c[0] in ("fmi2SetReal", "fmi2SetInteger"))
            assert set_call[1] == 3 and "non-finite value for ['%s']" % parameter in set_call[2][0][1], r
            continue
        assert exit_call[1] == 3 and step[1] == 3, r        # fmi2Error, never fmi2Fatal
        v = variables[parameter]
        message = exit_call[2][0][1]
        assert parameter in message and "outside [" in message, message
        low = str(float(v.min)) if v.type == "Real" else str(int(v.min))
        high = str(float(v.max)) if v.type == "Real" else str(int(v.max))
        assert f"outside [{low}, {high}]" in message, message
    assert refused >= 4 * sum(1 for v in md.modelVariables if v.causality == "parameter" and v.type != "Boolean")


@pytest.mark.parametrize("name", HELPERS)
def test_calls_out_of_order_or_of_the_wrong_kind_give_the_same_messages_and_fmi2error(flavours, name, tmp_path):
    runs = drive_both(flavours, "lifecycle", name, tmp_path)
    mismatches = [m for p, s in zip(runs["pythonfmu"], runs["standalone"]) for m in compare_calls(p, s)]
    assert not mismatches, "\n".join(mismatches[:5])
    by_case = {r["case"]: r for r in runs["standalone"]}
    for r in runs["standalone"]:
        assert 4 not in statuses(r), r                 # never fmi2Fatal
        for fname, status, messages in r["calls"]:
            assert (status == 3) == any(s == 3 for s, _ in messages) or fname == "fmi2GetBooleanStatus", r
    assert statuses(by_case["lifecycle:set_real_of_output"]) == [3, 3, 0, 0]   # refused; steps refused after it
    assert statuses(by_case["lifecycle:get_real_unknown_vr"]) == [3, 0, 0, 0]  # refused; nothing changed
    assert statuses(by_case["lifecycle:step_within_tolerance"]) == [0, 0, 0]
    assert statuses(by_case["lifecycle:recover_by_state"]) == [0, 0]
    assert statuses(by_case["lifecycle:recover_by_reset"]) == [0, 0, 0, 0]
    assert by_case["lifecycle:fixed_value_kept"]["kept"]
    status = by_case["lifecycle:status"]
    assert status["last_time"] == 0.01 and status["terminated"] == 1 and statuses(status) == [0, 3, 0]
    assert runs["pythonfmu"][-1]["terminated"] == 1


def _messages(record):
    return [m for _, _, messages in record["calls"] for _, m in messages]


@pytest.mark.parametrize("name, other", [("LuffHydraulics", "CraneController"), ("CraneController", "LuffHydraulics")])
def test_serialized_states_truncated_foreign_or_garbage_are_refused_with_the_same_messages(flavours, name, other,
                                                                                        tmp_path):
    runs = drive_both(flavours, "states", name, tmp_path, other)
    for p, s in zip(runs["pythonfmu"], runs["standalone"]):
        case = s["case"]
        # the same words; the standalone flavour parses the bytes at fmi2DeSerializeFMUstate
        # (fmi2Error there, the instance untouched), their contents at fmi2SetFMUstate
        first = [m for m in _messages(p) if "do_step" not in m][:1]
        assert [m for m in _messages(s) if "do_step" not in m][:1] == first, case
        assert 4 not in statuses(s)
        calls = {c[0]: c[1] for c in s["calls"]}
        if case.startswith("state:good") or case == "state:serialize_short_buffer" or case.endswith("handle"):
            assert [effective_status(c) for c in p["calls"]] == statuses(s), case
            assert p.get("same", True) and s.get("same", True), case
        elif "fmi2SetFMUstate" in calls:          # well-formed bytes, contents refused when set
            assert calls["fmi2DeSerializeFMUstate"] == 0 and calls["fmi2SetFMUstate"] == 3, case
            assert calls["fmi2DoStep"] == 3, case
        else:                                     # refused as bytes; the instance steps on
            assert calls["fmi2DeSerializeFMUstate"] == 3 and calls["fmi2DoStep"] == 0, case
    cases = [r["case"] for r in runs["standalone"]]
    assert {"state:truncated", "state:foreign", "state:garbage", "state:crafted_huge_count"} <= set(cases)


def _sanitized(tmp_path, fmu, name, flags):
    from tools import c_compiler
    src = tmp_path / name
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(src)
    lib = tmp_path / f"{name}.so"
    sources = sorted(str(p) for p in (src / "sources").glob("*.c"))
    subprocess.run([c_compiler(), *flags, "-shared", "-fPIC", "-I", str(src / "sources"), "-I",
                    str(builder.fmi_headers()), "-o", str(lib), *sources, "-lm"], check=True)
    return lib


def test_a_c_host_with_null_pointers_a_printf_logger_fuzzed_states_and_threads_under_asan(flavours, tmp_path):
    from tools import c_compiler
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O1", "-g", "-fno-omit-frame-pointer",
             "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    libs = [_sanitized(tmp_path, flavours["standalone"][n], n, flags) for n in HELPERS]
    host = tmp_path / "hostile_host"
    subprocess.run([c_compiler(), *flags, "-I", str(builder.fmi_headers()), "-o", str(host),
                    str(ROOT / "tests" / "standalone_hostile_host.c"), "-ldl", "-lpthread"], check=True)
    guids = [read_model_description(str(flavours["standalone"][n])).guid for n in HELPERS]
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=99",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    proc = subprocess.run([str(host), str(libs[0]), guids[0], str(libs[1]), guids[1]], capture_output=True,
                          text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-5000:]
    assert "ERROR: AddressSanitizer" not in proc.stderr and "runtime error" not in proc.stderr, proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    nulls = [line.split() for line in lines if line.startswith("null ")]
    assert len(nulls) > 50 and all(rec[-1] in ("0", "3", "NULL", "instance") for rec in nulls)
    assert [rec[1] for rec in nulls if rec[-1] == "instance"] == ["instantiate_no_logger"]
    # the printf-format logger printed the escaped message literally, the bad bytes as '?'
    evil = [line for line in lines if "do_step called before exit_initialization_mode" in line]
    assert evil == ["log 3 logStatusError: evil %s%n%x%%??\u00e9: do_step called before exit_initialization_mode"]
    assert "log 3 logStatusError: fmi2Instantiate: GUID {%s%n} does not match this FMU's " + guids[0] in lines
    assert lines.count("fuzz accepted 0 of 3000") == 2
    assert "threads 24 identical 24" in lines and lines[-1] == "failures 0"
    # without an instance there is no logger: said on stderr
    assert "fmi2DoStep: refused: the instance (fmi2Component) is NULL" in proc.stderr


def test_numbers_in_messages_are_written_as_python_writes_them(flavours, tmp_path):
    from tools import c_compiler
    src = tmp_path / "src"
    with zipfile.ZipFile(flavours["standalone"]["LuffHydraulics"]) as zf:
        zf.extractall(src)
    host = tmp_path / "text_host"
    subprocess.run([c_compiler(), "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(src / "sources"),
                    "-o", str(host), str(ROOT / "tests" / "standalone_text_host.c"),
                    str(src / "sources" / "fmu_text.c"), "-lm"], check=True)
    rng = random.Random(7)
    xs = [0.0, -0.0, 1.0, -1.5, 1e16, 1e15, 9999999999999998.0, 1e-4, 1e-5, 123456.0, 1234567.0, 0.1, 1 / 3,
          5e-324, 1.7976931348623157e308, math.inf, -math.inf, math.nan, 999999.5, 9.999995e-5, 0.0166667]
    for _ in range(20000):
        k = rng.random()
        if k < 0.4:
            xs.append(struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))[0])
        elif k < 0.7:
            xs.append(rng.uniform(-1, 1) * 10 ** rng.randint(-30, 30))
        else:
            xs.append(round(rng.uniform(-1e6, 1e6), rng.randint(0, 8)))
    text = "".join(f"{struct.unpack('<Q', struct.pack('<d', x))[0]:016x}\n" for x in xs)
    out = subprocess.run([str(host)], input=text, capture_output=True, text=True, check=True).stdout.splitlines()
    assert len(out) == len(xs)
    wrong = [(x, line) for x, line in zip(xs, out) if line != f"{x!r} {format(x, 'g')}"]
    assert not wrong, wrong[:5]
