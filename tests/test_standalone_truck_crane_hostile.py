"""The standalone TruckCrane FMU under the suite's hostile matrices, beside its pythonfmu
flavour (both through fmpy's FMU2Slave in subprocesses; a crash fails the test):
parameters x bad values, calls out of order, serialized states (truncated, garbage,
crafted, another model's, the other flavour's), wrong GUIDs, NULL pointers; and from a C
host (tests/standalone_hostile_host.c, natively): NULL pointers to every entry point, a
logger that takes the message as a printf format, 3,000 fuzzed states, instances of
TruckCrane and LuffHydraulics on eight threads at once.

Statuses: the standalone flavour answers the standard's fmi2Error where the Python slave
logs an error and pythonfmu answers fmi2OK (then fmi2Discard for the steps it refuses),
and it parses serialized bytes at fmi2DeSerializeFMUstate (fmi2Error there, the instance
untouched) where pythonfmu copies them and the slave refuses them at fmi2SetFMUstate.
Each flavour's own answer is tested; the messages are the same text.
"""
import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from crane_standalone import builder
from standalone_truck_crane_lib import (ROOT, TESTS, compare_calls, crane_fmus, drive_both,  # noqa: F401
                                        effective_status, flavour_dirs, round_off_refusal)
from standalone_driver import just_outside
from tools import c_compiler

OTHER = {"pythonfmu": "standalone", "standalone": "pythonfmu"}


def statuses(record):
    return [c[1] for c in record["calls"]]


def _messages(record, least=1):
    return [m for _, _, messages in record["calls"] for s, m in messages if s >= least]


def test_every_parameter_at_and_beyond_its_range_gives_the_same_refusal(crane_fmus, tmp_path):
    runs = drive_both(crane_fmus, "parameters", cwd=tmp_path)
    variables = {v.name: v for v in read_model_description(str(crane_fmus["standalone"])).modelVariables}
    mismatches, round_off = [], []
    for p, s in zip(runs["pythonfmu"], runs["standalone"]):
        differences = compare_calls(p, s, "parameters")
        name, label = s["case"].split("=")
        if differences and label in ("min", "max") and round_off_refusal(
                p, s, {name: float(getattr(variables[name], label))}):
            round_off.append(s["case"])     # the statics refuse it either way; which refusal is round-off
            continue
        mismatches += differences
    assert not mismatches, "\n".join(mismatches[:5])
    assert len(round_off) <= 2, round_off
    refused = 0
    for py, sa in zip(runs["pythonfmu"], runs["standalone"]):
        name, label = sa["case"].split("=")
        sa_calls, py_calls = {c[0]: c for c in sa["calls"]}, {c[0]: c for c in py["calls"]}
        if label in ("min", "max"):
            continue                         # inside the declared range (maybe not with the others)
        refused += 1
        if label in ("nan", "+inf", "-inf"):   # refused when set: the value stays the previous one
            set_call = next(c for c in sa["calls"] if c[0] == "fmi2SetReal")
            assert set_call[1] == 3 and f"non-finite value for ['{name}']" in set_call[2][0][1], sa
            continue
        # the physics package's message: name, value and allowed range; fmi2Error from the
        # standalone flavour at exitInitialization and for the step after it; pythonfmu
        # answers fmi2OK there with the same message, fmi2Discard for the step
        v = variables[name]
        message = sa_calls["fmi2ExitInitializationMode"][2][0][1]
        low, high = float(v.min), float(v.max)
        value = ({"below": int(low) - 1, "above": int(high) + 1, "int_min": -2**31, "int_max": 2**31 - 1}[label]
                 if v.type == "Integer" else just_outside(low, -1) if label == "below" else just_outside(high, +1))
        assert message == f"parameters: parameter {name} = {value!r} is outside the allowed range [{low:g}, {high:g}]", \
            message
        assert sa_calls["fmi2ExitInitializationMode"][1] == 3 and sa_calls["fmi2DoStep"][1] == 3, sa
        assert py_calls["fmi2ExitInitializationMode"][1] == 0 and py_calls["fmi2DoStep"][1] == 2, py
        assert py_calls["fmi2ExitInitializationMode"][2][0] == [3, message]
    assert all(4 not in statuses(r) for f in ("pythonfmu", "standalone") for r in runs[f])
    n_parameters = sum(1 for v in variables.values() if v.causality == "parameter" and v.type != "Boolean")
    assert n_parameters > 100 and refused >= 4 * n_parameters
    print(f"\n{len(runs['standalone'])} parameter cases, {refused} refused, the same messages; refused starts "
          f"whose refusal the Python reference changes within 4 ulp: {round_off or 'none'}")


def test_calls_out_of_order_or_of_the_wrong_kind_give_the_same_messages(crane_fmus, tmp_path):
    runs = drive_both(crane_fmus, "lifecycle", cwd=tmp_path)
    mismatches = [m for p, s in zip(runs["pythonfmu"], runs["standalone"]) for m in compare_calls(p, s, "lifecycle")]
    assert not mismatches, "\n".join(mismatches[:5])
    sa = {r["case"]: r for r in runs["standalone"]}
    py = {r["case"]: r for r in runs["pythonfmu"]}
    for r in runs["standalone"]:
        assert 4 not in statuses(r), r                 # never fmi2Fatal
        for fname, status, messages in r["calls"]:   # fmi2Error exactly where an error is said
            assert (status == 3) == any(s == 3 for s, _ in messages) or fname == "fmi2GetBooleanStatus", r
    # an output set: refused, and the steps after it (the error state); pythonfmu: its
    # slave logs the error with fmi2OK, refuses the step with fmi2Discard
    assert statuses(sa["lifecycle:set_real_of_output"]) == [3, 3, 0, 0]
    assert statuses(py["lifecycle:set_real_of_output"]) == [0, 2, 0, 0]
    # an unknown value reference: refused by the C code of both flavours, nothing changes
    assert statuses(sa["lifecycle:get_real_unknown_vr"]) == statuses(py["lifecycle:get_real_unknown_vr"]) == [3, 0, 0, 0]
    assert statuses(sa["lifecycle:step_back_in_time"])[:2] == [0, 3]
    assert statuses(py["lifecycle:step_back_in_time"])[:2] == [0, 2]
    assert statuses(sa["lifecycle:recover_by_state"]) == statuses(py["lifecycle:recover_by_state"]) == [0, 0]
    assert sa["lifecycle:fixed_value_kept"]["kept"] and py["lifecycle:fixed_value_kept"]["kept"]
    # fmi2Terminated after a refused step; the time of the last completed step
    for f, refused in (("standalone", 3), ("pythonfmu", 2)):
        status = {r["case"]: r for r in runs[f]}["lifecycle:status"]
        assert status["last_time"] == 0.01 and status["terminated"] == 1 and statuses(status) == [0, refused, 0]


def test_serialized_states_good_bad_foreign_or_of_the_other_flavour(flavour_dirs, crane_fmus, tmp_path):
    other_flavour = {f: crane_fmus[OTHER[f]] for f in OTHER}
    other_model = {f: flavour_dirs[f] / "LuffHydraulics.fmu" for f in OTHER}
    runs = drive_both(crane_fmus, "states", other_flavour, other_model, cwd=tmp_path)
    cases = [r["case"] for r in runs["standalone"]]
    assert {"state:truncated", "state:foreign", "state:other_model", "state:garbage", "state:crafted_sub_step",
            "state:crafted_huge_count", "state:crafted_parameter_out_of_range"} <= set(cases)
    for py, sa in zip(runs["pythonfmu"], runs["standalone"]):
        case = sa["case"]
        # the same words (status-OK lines aside: a restore with other parameters rebuilds
        # the model, and each flavour says which kernel it built)
        assert _messages(py)[:1] == _messages(sa)[:1], case
        assert 4 not in statuses(sa) + statuses(py), case
        sa_calls, py_calls = {c[0]: c[1] for c in sa["calls"]}, {c[0]: c[1] for c in py["calls"]}
        if case.startswith(("state:good", "state:other_load")) or case in ("state:serialize_short_buffer",
                                                                           "state:other_instance_handle"):
            assert [effective_status(c) for c in py["calls"]] == statuses(sa), case
            assert py.get("same", True) and sa.get("same", True), case
        elif "fmi2SetFMUstate" in sa_calls:     # well-formed bytes, contents refused when set
            assert sa_calls["fmi2DeSerializeFMUstate"] == 0 and sa_calls["fmi2SetFMUstate"] == 3, case
            assert sa_calls["fmi2DoStep"] == 3, case
        else:                                   # refused as bytes; the instance steps on
            assert sa_calls["fmi2DeSerializeFMUstate"] == 3 and sa_calls["fmi2DoStep"] == 0, case
        if not case.startswith(("state:good", "state:other_load", "state:serialize", "state:other_instance")):
            # pythonfmu copies any bytes; its slave refuses them when set, the step after
            assert py_calls["fmi2DeSerializeFMUstate"] == 0 and py_calls["fmi2SetFMUstate"] == 0, case
            assert py_calls["fmi2DoStep"] == 2 and "FMU state refused: " in _messages(py)[0], case
    by_case = {r["case"]: r for r in runs["standalone"]}
    # the other flavour's state: another identity (another GUID), refused as bytes
    assert _messages(by_case["state:foreign"]) == [
        "states: FMU state refused: state of another FMU (its identity does not match this FMU's variables)"]
    assert "sub-step 1e-300 s, these parameters give" in _messages(by_case["state:crafted_sub_step"])[0]
    # a state taken with other parameters simulates with them, bit for bit
    for f in ("pythonfmu", "standalone"):
        other = {r["case"]: r for r in runs[f]}["state:other_load.mass"]
        assert other["same"] and other["read_back"] == other["value"] == 1000.0, (f, other)


def _shim_driver(suite, fmu, cwd):
    proc = subprocess.run([sys.executable, str(TESTS / "shim_driver.py"), suite, str(fmu)], capture_output=True,
                          text=True, cwd=cwd, timeout=300, env=dict(os.environ, PYTHONPATH=str(ROOT / "fmu_src")))
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert out[-1] == {"case": "done"}
    return out[:-1], proc.stderr


def test_wrong_guids_are_refused_with_the_same_message_but_for_the_bytes_shown(crane_fmus, tmp_path):
    (py, _), (sa, _) = (_shim_driver("guid", crane_fmus[f], tmp_path) for f in ("pythonfmu", "standalone"))
    assert [r["case"] for r in py] == [r["case"] for r in sa] and len(sa) == 14
    own = {f: read_model_description(str(crane_fmus[f])).guid for f in crane_fmus}
    for p, s in zip(py, sa):
        if s["case"] == "guid:own":          # the FMU's own: instantiated, runs
            assert s["worst"] == p["worst"] == 0 and s["outputs_finite"] and p["outputs_finite"]
            continue
        assert not p["instantiated"] and not s["instantiated"], (p, s)
        assert len(s["log"]) == len(p["log"]) == 1, (p, s)
        # the GUIDs given are made from each flavour's own
        sa_text, py_text = ((r["log"][0].replace(r["guid"], "GIVEN") if r.get("guid") else r["log"][0]).replace(
            own[f], "OWN") for r, f in ((s, "standalone"), (p, "pythonfmu")))
        if s["case"] == "guid:non_ascii":
            # pythonfmu's shim shows every byte outside printable ASCII as '?', the
            # standalone layer keeps valid UTF-8 (and shows invalid bytes as '?')
            assert py_text == "fmi2Instantiate: GUID gu??d??? does not match this FMU's OWN"
            assert sa_text == "fmi2Instantiate: GUID GIVEN does not match this FMU's OWN" and s.get("guid") == "gu\u00efd\u2603"
        else:
            assert sa_text == py_text, (p, s)


def test_null_and_bad_pointers_through_fmpy_give_fmi2error_and_the_instance_steps_on(crane_fmus, tmp_path):
    (py, _), (sa, sa_err) = (_shim_driver("pointers", crane_fmus[f], tmp_path) for f in ("pythonfmu", "standalone"))
    assert [r["case"] for r in py] == [r["case"] for r in sa] and len(sa) == 34
    for p, s in zip(py[:-1], sa[:-1]):
        assert s["status"] == s["expected"] == p["status"] and s["step"] == p["step"] == 0, (p, s)
        if "no_instance" in s["case"]:
            # no instance, no logger: the standalone layer says it on stderr; pythonfmu's
            # shim through the logger of the latest instance it made
            assert s["log"] == [] and len(p["log"]) == 1, (p, s)
            assert p["log"][0].endswith("refused: the instance (fmi2Component) is NULL"), p
        else:
            assert s["log"] == p["log"], (p, s)
    assert "fmi2DoStep: refused: the instance (fmi2Component) is NULL" in sa_err
    assert sa[-1]["finite"] and math.isclose(sa[-1]["t"], 0.33)


def _extract(fmu, into: Path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(into)
    return into


def test_a_c_host_with_null_pointers_a_printf_logger_fuzzed_states_and_threads(flavour_dirs, tmp_path):
    cc = c_compiler("the hostile C host")
    host = tmp_path / "hostile_host"
    subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-I", str(builder.fmi_headers()),
                    "-o", str(host), str(TESTS / "standalone_hostile_host.c"), "-ldl", "-lpthread"], check=True)
    fmus = [flavour_dirs["standalone"] / f"{n}.fmu" for n in ("TruckCrane", "LuffHydraulics")]
    libs = [_extract(f, tmp_path / f.stem) / "binaries" / "linux64" / f"{f.stem}.so" for f in fmus]
    guids = [read_model_description(str(f)).guid for f in fmus]
    proc = subprocess.run([str(host), str(libs[0]), guids[0], str(libs[1]), guids[1]], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    nulls = [line.split() for line in lines if line.startswith("null ")]
    assert len(nulls) > 50 and all(rec[-1] in ("0", "3", "NULL", "instance") for rec in nulls)
    assert [rec[1] for rec in nulls if rec[-1] == "instance"] == ["instantiate_no_logger"]
    # the printf-format logger printed the escaped message literally, the bad bytes as '?'
    assert [line for line in lines if "do_step called before exit_initialization_mode" in line] == [
        "log 3 logStatusError: evil %s%n%x%%??\u00e9: do_step called before exit_initialization_mode"]
    assert "log 3 logStatusError: fmi2Instantiate: GUID {%s%n} does not match this FMU's " + guids[0] in lines
    assert lines.count("fuzz accepted 0 of 3000") == 2
    # 24 runs of 400 steps with a state round trip, TruckCrane and LuffHydraulics on
    # eight threads at once, each the same as the run alone
    assert "threads 24 identical 24" in lines and lines[-1] == "failures 0"
    assert "fmi2DoStep: refused: the instance (fmi2Component) is NULL" in proc.stderr


def test_instance_pointers_it_did_not_hand_out_are_refused_untouched(flavour_dirs, tmp_path):
    # garbage, readable non-instance heap, freed and another FMU's instances, and FMU
    # states not handed out: before the layer kept a registry of live instances, the
    # first garbage pointer (0x10) segfaulted the host
    sa = flavour_dirs["standalone"]
    proc = subprocess.run([sys.executable, str(TESTS / "shim_driver.py"), "registry", str(sa / "TruckCrane.fmu"),
                           str(sa / "LuffHydraulics.fmu")], capture_output=True, text=True, cwd=tmp_path,
                          timeout=300, env=dict(os.environ, PYTHONPATH=str(ROOT / "fmu_src")))
    assert proc.returncode == 0, proc.stderr[-3000:]
    records = {r["case"]: r for r in (json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{"))}
    instance = [r for c, r in records.items() if c.startswith("instance:")]
    state = [r for c, r in records.items() if c.startswith("state:") and c != "state:valid"]
    assert len(instance) == 4 * 31 and len(state) == 4 * 5
    for r in instance + state:
        assert r["status"] in (3, None) and r["step"] == 0, r          # fmi2Error; None: fmi2FreeInstance
    # the standalone layer says so on stderr (it has no logger of a live instance to use)
    assert proc.stderr.count("was not created by this FMU or was freed already; it is left alone") >= 4 * 31
    valid = records["state:valid"]
    assert valid["same_handle"] and valid["statuses"] == [0] * 8 and valid["copy_after_free"] is None
    assert records["after_all"] == dict(case="after_all", finite=True, other_step=0)
