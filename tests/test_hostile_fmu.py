"""The three FMUs under hostile use, driven through fmpy's FMU2Slave in subprocesses.

Each suite of tests/hostile_driver.py runs many cases in one child process, so that
a crash of the host (segfault, abort, fmi2Fatal) fails the test and names the case.
What must hold everywhere: no fmi2Fatal, no crash; every refusal is fmi2Discard on
the next doStep with an error message in the host's log that names the cause. The
second half tests the C shim in front of pythonfmu's library (crane_fmi/shim_src), which
answers what never reaches Python: a wrong GUID, NULL pointers, instance and state pointers
it did not hand out, String calls
(fmi2Error at once, the instance steps on), calls after fmi2Fatal; and hosts without
Python (a C program, the Ecos CLI, the win64 shim under wine).
"""
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import tools
from crane_fmi import shim_build
from tools import c_compiler, need, need_module, need_tool, on_ci

ROOT = Path(__file__).resolve().parent.parent
DRIVER = Path(__file__).resolve().parent / "hostile_driver.py"
FMUS = ["TruckCrane", "LuffHydraulics", "CraneController"]
FMI_OK, FMI_DISCARD, FMI_ERROR, FMI_FATAL = 0, 2, 3, 4


@pytest.fixture(scope="session")
def hostile_fmus(project_build):
    return {name: project_build / f"{name}.fmu" for name in FMUS}     # tests/project_build.py


def drive(*args, cwd, driver=DRIVER):
    """Run one suite in a child process; the records, after checking it ended cleanly."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "fmu_src"))
    proc = subprocess.run([sys.executable, str(driver), *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)
    records = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    last = records[-1]["case"] if records else "(none)"
    assert proc.returncode == 0, f"host died (rc {proc.returncode}) after case {last}: {proc.stderr[-2000:]}"
    assert last == "done"
    return records[:-1]


def assert_no_fatal(records):
    fatal = [r["case"] for r in records if r.get("worst", 0) >= FMI_FATAL]
    assert not fatal, fatal


@pytest.mark.parametrize("name", FMUS)
def test_every_parameter_at_its_limits_and_beyond(hostile_fmus, name, tmp_path):
    records = drive("parameters", hostile_fmus[name], cwd=tmp_path)
    assert_no_fatal(records)
    parameters = {r["parameter"] for r in records}
    assert len(records) >= 2 * len(parameters) and len(parameters) > 10
    for r in records:
        if not r["inside"]:    # refused: the step is discarded, the log names the parameter
            assert r["worst"] == FMI_DISCARD and any(r["parameter"] in m for m in r["errors"]), r
        elif r["worst"] == FMI_OK:  # accepted: finite results
            assert r["finite"] and not r["errors"], r
        else:                  # a value inside its own range, refused with the reason
            assert r["worst"] == FMI_DISCARD and r["errors"], r
    print(f"{name}: {len(records)} parameter cases, "
          f"{sum(r['worst'] == FMI_OK for r in records)} accepted")


@pytest.mark.parametrize("name", FMUS)
def test_foreign_broken_and_crafted_states_are_refused_and_never_unpickled(hostile_fmus, name, tmp_path):
    other = hostile_fmus["LuffHydraulics" if name != "LuffHydraulics" else "CraneController"]
    marker = tmp_path / "unpickled"
    records = drive("states", hostile_fmus[name], other, marker, cwd=tmp_path)
    assert_no_fatal(records)
    bad = [r for r in records if not r["case"].startswith(("state:good", "state:other"))]
    assert len(bad) >= 17
    for r in bad:
        assert r["step_status"] == FMI_DISCARD, r
        assert any("FMU state refused" in m for m in r["errors"]), r
        assert not r["marker_exists"], r
    assert not marker.exists()
    good = [r for r in records if r["case"].startswith("state:good")]
    assert len(good) == 2 and all(r["same"] and r["worst"] == FMI_OK for r in good), good
    if name == "TruckCrane":   # a state taken with other parameters simulates with them
        (other_params,) = [r for r in records if r["case"].startswith("state:other")]
        assert other_params["same"] and other_params["read_back"] == other_params["value"], other_params


@pytest.mark.parametrize("name", FMUS)
def test_calls_out_of_order_or_of_the_wrong_kind_are_refused(hostile_fmus, name, tmp_path):
    records = drive("lifecycle", hostile_fmus[name], cwd=tmp_path)
    assert_no_fatal(records)
    by_case = {r["case"]: r for r in records}
    assert "lifecycle:free_after_all" in by_case
    refused = [r for c, r in by_case.items() if c.startswith("lifecycle:") and "after" in r
               and c != "lifecycle:get_state_only"]
    assert len(refused) >= 22
    # String calls (the FMUs have none), value references that are not the FMU's of that
    # type and a serialize buffer shorter than the state are answered by the C shim:
    # fmi2Error at once, the instance steps on; without the shim the slave refuses the
    # next step (pythonfmu itself copies a truncated state and answers OK)
    shimmed = shim_build.compiler("linux64") is not None
    by_shim = ("_string", "unknown_vr", "huge_vr", "integer_of_real", "serialize_short")
    assert sum(any(k in r["case"] for k in by_shim) for r in refused) == 11
    for r in refused:
        if any(k in r["case"] for k in by_shim) and shimmed:
            assert r["worst"] == FMI_ERROR and r["errors"] and dict(r["statuses"])["doStep"] == FMI_OK, r
        elif "serialize_short" in r["case"]:
            continue
        else:
            assert r["worst"] == FMI_DISCARD and r["errors"], r  # refused, with the cause
        assert r["after"] == [FMI_OK, FMI_OK], r                 # still answers get and terminate
    assert by_case["lifecycle:get_state_only"]["worst"] == FMI_OK
    assert by_case["lifecycle:step_before_init"]["worst"] == FMI_DISCARD
    assert by_case["lifecycle:fixed_value_kept"]["kept"]
    assert by_case["lifecycle:recover_by_state"]["worst"] == FMI_OK
    assert by_case["lifecycle:recover_by_reset"]["worst"] == FMI_OK


@pytest.mark.parametrize("name, package", [("TruckCrane", "truck_crane"), ("LuffHydraulics", "crane_parts")])
def test_an_fmu_without_its_bundled_physics_refuses_the_hosts_copy(hostile_fmus, name, package, tmp_path):
    # the host can import the project's packages (PYTHONPATH): the FMU must not use them
    (record,) = drive("unbundled", hostile_fmus[name], package, cwd=tmp_path)
    assert record["worst"] == FMI_DISCARD, record
    assert any(f"{package}" in m and "not bundled in this FMU" in m for m in record["errors"]), record


def test_fmus_of_one_build_run_one_after_another_share_their_common_package(hostile_fmus, tmp_path):
    # crane_fmi is the same bytes in all three: the later FMUs reuse TruckCrane's modules
    # after fmpy deleted its extraction, and import the parts it never needed (their own
    # tables) from their own extraction (before that fix: ModuleNotFoundError, fmi2Fatal)
    # (TruckCrane twice: the second extraction is the one deleted last)
    records = drive("sequence", hostile_fmus["TruckCrane"], *(hostile_fmus[n] for n in FMUS), cwd=tmp_path)
    assert [r["t_end"] for r in records] == [pytest.approx(0.1)] * 4, records
    assert [r["slave_base_as_before"] for r in records] == [False, True, True, True], records


@pytest.mark.parametrize("name", FMUS)
def test_instantiations_of_one_extraction_keep_one_slave_class(hostile_fmus, name, tmp_path):
    # pythonfmu runs the slave module again at every instantiation and leaks the new
    # class (bench_memory --dist: TruckCrane 25.1 -> 9.6 kB per simulate_fmu call with
    # one class); it also drops a reference to the module's namespace each time, which
    # the leaked classes had held up (without the kept reference: NameError, fmi2Fatal
    # in the 10th instantiation)
    (r,) = drive("classes", hostile_fmus[name], cwd=tmp_path)
    assert r["worst"] == [FMI_OK] * 15, r
    assert r["classes"] == 1 and r["stand_ins"] == 1, r      # and the one stand-in findClass sees


MARKER = """

# test-only: this build's instances start with a marked output (crane_fmi/builder.py
# names the slave module after the build, so it is imported as itself)
_unmarked_init = TruckCrane.__init__


def _marked_init(self, **kwargs):
    _unmarked_init(self, **kwargs)
    first_output = [v.name for v in TABLE if v.causality == "output" and v.type == "Real"][0]
    self.values[TABLE.value_reference(first_output)] = 4242.0


TruckCrane.__init__ = _marked_init
"""


def test_two_builds_of_one_fmu_in_one_process_each_run_their_own_code_or_are_refused(hostile_fmus, tmp_path):
    # before: pythonfmu imported the slave module by its script name, and a second build
    # got the first build's cached module and class (ran the first build's code, silently)
    src = ROOT / "fmu_src"
    marked = tmp_path / "marked" / "truck_crane_slave.py"
    marked.parent.mkdir()
    marked.write_text((src / "crane_fmi/slaves/truck_crane_slave.py").read_text() + MARKER)
    changed = tmp_path / "changed_src" / "truck_crane"      # other bytes in one physics file
    shutil.copytree(src / "truck_crane", changed, ignore=shutil.ignore_patterns("__pycache__", ".*"))
    (changed / "simulator.py").write_text((changed / "simulator.py").read_text() + "\n# another build\n")
    build = ("import sys; from crane_fmi.builder import build_fmu; "
             "build_fmu(sys.argv[1], sys.argv[2], project_files=sys.argv[3:], quiet=True)")
    env = dict(os.environ, PYTHONPATH=str(src))
    for script, dest, physics in ((marked, "m", src / "truck_crane"), (src / "crane_fmi/slaves/truck_crane_slave.py",
                                                                        "c", changed)):
        subprocess.run([sys.executable, "-c", build, str(script), str(tmp_path / dest), str(src / "crane_fmi"),
                        str(physics)], check=True, env=env, capture_output=True, timeout=300)
    own, changed_run, first_after = drive("builds", hostile_fmus["TruckCrane"], tmp_path / "m/TruckCrane.fmu",
                                          tmp_path / "c/TruckCrane.fmu", cwd=tmp_path)
    # the official build and the marked one: each its own slave module and class
    assert own["before_init"][0] != 4242.0 and own["before_init"][1] == 4242.0, own
    assert own["worst"] == [FMI_OK, FMI_OK] and own["logs"] == [[], []], own
    assert len(own["slave_modules"]) == 2, own
    # other bytes in truck_crane: one copy of a package per process, so refused, with
    # both builds' digests named; the running build's modules stay in place
    assert changed_run["worst"] == FMI_DISCARD, changed_run
    first_digest, changed_digest = changed_run["digests"]
    assert first_digest != changed_digest
    refusal = [m for m in changed_run["log"] if "bundles truck_crane" in m and "but this process already runs build" in m]
    assert refusal and first_digest in refusal[0] and changed_digest in refusal[0], changed_run["log"]
    assert changed_run["modules_changed"] == [], changed_run
    assert first_after["worst"] == FMI_OK, first_after
    assert first_after["truck_crane"].startswith(first_after["first_dir"] + os.sep), first_after


@pytest.mark.parametrize("name, package, physics", [("TruckCrane", "truck_crane", "truck_crane.simulator"),
                                                     ("LuffHydraulics", "crane_parts", "crane_parts.luff_hydraulics"),
                                                     ("CraneController", "crane_parts", "crane_parts.crane_controller")])
def test_a_second_extraction_of_one_build_reuses_its_bundled_modules(hostile_fmus, name, package, physics, tmp_path):
    # a host calling simulate_fmu in a loop: pythonfmu keeps every slave class alive, so
    # each extraction importing its own copy of the packages grew the host ~250-550 kB
    physics_file = physics.replace(".", "/") + ".py"
    first, again, missing, gone, other = drive("reextraction", hostile_fmus[name], package, physics_file,
                                               cwd=tmp_path)
    assert first["worst"] == FMI_OK, first
    # the first extraction's folder deleted: the next one runs on the modules already loaded
    assert again["worst"] == FMI_OK, again
    assert again["new"] == [], again["new"]
    assert physics in again["kept"] and "crane_fmi.slave_base" in again["kept"], again["kept"]
    if name == "TruckCrane":   # still the compiled kernel, though its sources are gone
        assert any("native kernel" in m for m in again["log"]), again["log"]
    # the same build with its physics removed, after complete extractions in this
    # process: pythonfmu takes the slave class it already imported without running the
    # slave module again; the guard checks this extraction's own files at initialization
    # (before: the first extraction's deleted copy ran, status OK)
    for rec, gone_file in ((missing, package + "/__init__.py"), (gone, physics_file)):
        assert rec["worst"] == FMI_DISCARD, rec
        assert any("not bundled in this FMU" in m and gone_file in m and "is missing" in m
                   for m in rec["errors"]), rec["errors"]
    # the digest file changed alone (same slave module, same package bytes): runs; a
    # real second build is test_two_builds_of_one_fmu_in_one_process_...
    assert other["worst"] == FMI_OK, other


def test_a_rigid_rope_paying_out_onto_a_landed_load_goes_slack(hostile_fmus, tmp_path):
    # before: the step where the rope would push the landed load was refused (t = 1.72 s)
    (r,) = drive("rigid_rope", hostile_fmus["TruckCrane"], cwd=tmp_path)
    assert r["worst"] == FMI_OK and not r["errors"] and abs(r["t"] - 6.0) < 1e-9, r["errors"]
    rows = dict(zip(r["names"], zip(*r["rows"])))
    rope, slack, ground = (np.array(rows[n]) for n in ("rope.force", "rope.slack", "load.on_ground"))
    assert (rope >= 0.0).all() and (rope[slack == 1] == 0.0).all()
    assert (slack == 1).sum() > 100 and (ground[slack == 1] == 1).all()   # slack with the load down
    assert ground[-1] == 0 and rope[-1] > 0.0                          # lifted again
    assert not any(rows["stability.tipped"]) and max(rows["boom.tip.z"]) < 12.4
    assert np.all(np.diff(rows["energy.dissipated"]) >= 0.0)


# ---- the C shim in front of pythonfmu's library (crane_fmi/shim_src) -------------------
SHIM_DRIVER = Path(__file__).resolve().parent / "shim_driver.py"
FMI2_FUNCTIONS = re.findall(r"X\((fmi2\w+)\)", (ROOT / "fmu_src/crane_fmi/shim_src/fmi2_shim.h").read_text())


def shim_drive(suite, fmu, cwd, *more):
    return drive(suite, fmu, *more, cwd=cwd, driver=SHIM_DRIVER)


def test_the_shim_declares_the_whole_fmi2_co_simulation_api():
    # FMI 2.0: 25 common functions and 9 of co-simulation, fmi2Functions.h order aside
    assert len(FMI2_FUNCTIONS) == len(set(FMI2_FUNCTIONS)) == 34
    assert {"fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2GetDirectionalDerivative",
            "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate", "fmi2GetStringStatus"} <= set(FMI2_FUNCTIONS)


@pytest.mark.parametrize("platform", ["linux64", "win64"])
def test_the_shim_compiles_without_warnings(platform, tmp_path):
    cc = need(shim_build.compiler(platform), f"no C compiler for the {platform} shim")
    (tmp_path / "shim_config.h").write_text('#define SHIM_LIBPYTHON "x"\n#define SHIM_LIBPYTHON_SONAME "y"\n')
    for source in shim_build._SOURCES[platform]:
        res = subprocess.run([cc, *shim_build.CFLAGS, *shim_build._PLATFORM_FLAGS[platform], "-Werror", "-c",
                              "-I", str(tmp_path), "-I", str(shim_build.SHIM_SRC), str(shim_build.SHIM_SRC / source),
                              "-o", str(tmp_path / "shim.o")], capture_output=True, text=True)
        assert res.returncode == 0, (source, res.stderr)


@pytest.mark.parametrize("found", [None, "false"])
def test_without_a_working_compiler_the_build_warns_and_keeps_pythonfmus_library(found, monkeypatch):
    md = b'<fmiModelDescription guid="g-1"><CoSimulation modelIdentifier="M"/></fmiModelDescription>'
    entries = {"modelDescription.xml": md, "binaries/linux64/M.so": b"pythonfmu", "binaries/win64/M.dll": b"dll"}
    monkeypatch.setattr(shim_build, "compiler",
                        lambda platform: shutil.which(found) if found else None)    # not a tool check
    warnings = []
    assert shim_build.install_shim(entries, warn=warnings.append) == []
    assert entries["binaries/linux64/M.so"] == b"pythonfmu" and len(entries) == 3
    assert len(warnings) == 2 and all("binary is pythonfmu's own" in w for w in warnings), warnings


@pytest.mark.parametrize("name", FMUS)
def test_fmu_binaries_are_the_shim_with_pythonfmus_library_beside_it(hostile_fmus, name):
    import pythonfmu
    from fmpy import read_model_description
    md = read_model_description(str(hostile_fmus[name]))
    assert not [v.name for v in md.modelVariables if v.type == "String"]    # what the shim assumes
    with zipfile.ZipFile(hostile_fmus[name]) as zf:
        names = set(zf.namelist())
        shipped = Path(pythonfmu.__file__).parent / "resources" / "binaries"
        for platform, own, inner in (("linux64", ".so", "libpythonfmu-export.so"),
                                     ("win64", ".dll", "pythonfmu-export.dll")):
            if not (on_ci() or shim_build.compiler(platform)):
                continue
            assert f"binaries/{platform}/{name}{own}" in names and f"binaries/{platform}/{inner}" in names
            assert zf.read(f"binaries/{platform}/{inner}") == (shipped / platform / inner).read_bytes()
            assert zf.read(f"binaries/{platform}/{name}{own}") != (shipped / platform / inner).read_bytes()
            assert md.guid.encode() in zf.read(f"binaries/{platform}/{name}{own}")


@pytest.mark.parametrize("name", FMUS)
def test_a_wrong_guid_is_refused_with_a_log_line_and_the_right_one_works(hostile_fmus, name, tmp_path):
    records = {r["case"]: r for r in shim_drive("guid", hostile_fmus[name], tmp_path)}
    wrong = [r for c, r in records.items() if c != "guid:own"]
    assert len(wrong) == 13
    for r in wrong:
        assert not r["instantiated"], r
        assert len(r["log"]) == 1 and r["log"][0].startswith("fmi2Instantiate: "), r
    for r in wrong[:9]:             # fmi2Instantiate: GUID <given> does not match this FMU's <own>
        # printable ASCII kept, any other byte as "?", "%" doubled (hosts may printf the message)
        given = "".join(chr(b) if 0x20 <= b < 0x7f else "?" for b in r["guid"].encode()).replace("%", "%%")
        assert r["log"][0].startswith(f"fmi2Instantiate: GUID {given[:90]}"), r
        assert r["log"][0].endswith(f"does not match this FMU's {r['own']}"), r
    assert records["guid:own"]["worst"] == FMI_OK and records["guid:own"]["outputs_finite"]


@pytest.mark.parametrize("name", FMUS)
def test_null_and_garbage_pointers_and_string_calls_give_fmi2error_and_the_instance_steps_on(
        hostile_fmus, name, tmp_path):
    records = shim_drive("pointers", hostile_fmus[name], tmp_path)
    cases, after = records[:-1], records[-1]
    assert len(cases) == 33 and sum(r["expected"] == FMI_ERROR for r in cases) == 29
    for r in cases:
        assert r["status"] == r["expected"] and r["step"] == FMI_OK, r
        if r["expected"] == FMI_ERROR:   # with the cause
            assert len(r["log"]) == 1 and "refused" in r["log"][0], r
        if "no_instance" in r["case"]:
            assert "the instance (fmi2Component) is NULL" in r["log"][0], r
    by_case = {r["case"]: r for r in cases}
    assert "value reference 0 (the first given) is not a String variable" in \
        by_case["pointers:set_string_garbage_pointers"]["log"][0]
    assert after["finite"] and abs(after["t"] - 0.33) < 1e-9, after


@pytest.mark.parametrize("name, other", [("TruckCrane", "LuffHydraulics"), ("CraneController", "TruckCrane")])
def test_instance_and_state_pointers_the_shim_did_not_hand_out_are_refused_untouched(hostile_fmus, name, other,
                                                                                      tmp_path):
    # unshimmed, or without the registries, the first garbage instance segfaults the host
    records = {r["case"]: r for r in shim_drive("registry", hostile_fmus[name], tmp_path, hostile_fmus[other])}
    instance = [r for c, r in records.items() if c.startswith("instance:")]
    state = [r for c, r in records.items() if c.startswith("state:") and c != "state:valid"]
    taking_an_instance = [f for f in FMI2_FUNCTIONS if f not in ("fmi2GetTypesPlatform", "fmi2GetVersion",
                                                                 "fmi2Instantiate")]
    assert len(taking_an_instance) == 31
    for kind in ("garbage", "heap", "freed", "other_fmu"):
        assert sorted(c.split(":")[2] for c in records if c.startswith(f"instance:{kind}:")) == \
            sorted(taking_an_instance)
    assert len(instance) == 4 * 31 and len(state) == 4 * 5
    for r in instance + state:
        assert r["status"] in (FMI_ERROR, None) and r["step"] == FMI_OK, r      # None: fmi2FreeInstance
        assert len(r["log"]) == 1, r
    for r in instance:
        assert "was not created by this FMU or was freed already; it is left alone" in r["log"][0], r
    for r in state:
        assert "FMUstate was not handed out by this instance, or was freed already" in r["log"][0], r
    valid = records["state:valid"]
    # get into a live handle overwrites it in place; its copy restores the later time
    assert valid["same_handle"] and valid["statuses"] == [FMI_OK] * 8 and valid["copy_after_free"] is None
    assert "was not created by this FMU or was freed already" in records["double_free"]["log"][0]
    assert records["double_free"]["step"] == FMI_OK
    assert records["after_all"] == dict(case="after_all", finite=True, other_step=FMI_OK)


RAISER = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Raiser(Fmi2Slave):
    """Raises in do_step: pythonfmu 0.7.0 answers fmi2Fatal."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 1.5
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        raise RuntimeError("deliberate failure in do_step")
'''


def test_after_fmi2fatal_nothing_reaches_pythonfmu_and_the_host_survives(tmp_path):
    # not one of our FMUs (they never let pythonfmu go fatal): a bare pythonfmu slave
    # that raises, shimmed as ours are. Unshimmed, fmi2Terminate after the fatal step
    # segfaults the host.
    (tmp_path / "raiser_slave.py").write_text(RAISER)
    subprocess.run([sys.executable, "-c", "from pythonfmu.builder import FmuBuilder; "
                    "FmuBuilder.build_FMU('raiser_slave.py', dest='.')"], cwd=tmp_path, check=True,
                   capture_output=True)
    need(shim_build.compiler("linux64"), "no C compiler for the linux64 shim")
    fmu = tmp_path / "Raiser.fmu"
    assert "linux64" in shim_build.shim_fmu(fmu, warn=print)
    (r,) = shim_drive("fatal", fmu, tmp_path)
    assert r["first"] == FMI_FATAL
    assert r["later"] == dict.fromkeys(["getReal", "setReal", "doStep", "getBooleanStatus", "reset",
                                        "terminate"], FMI_FATAL), r
    assert len(r["refusals"]) == 6 and all("answered fmi2Fatal before" in m for m in r["refusals"]), r
    assert len(r["freed"]) == 1 and "not passed on after fmi2Fatal" in r["freed"][0], r
    assert r["other"] == [FMI_OK, 1.5], r       # another instance in the process still answers


@pytest.mark.parametrize("name", FMUS)
def test_pythonfmus_library_is_unloaded_with_the_shim(hostile_fmus, name, tmp_path):
    # kept loaded, each fresh extraction cost a host 292-304 kB (bench/bench_memory.py)
    if not sys.platform.startswith("linux"):
        pytest.skip("reads /proc/self/maps")
    (r,) = shim_drive("unload", hostile_fmus[name], tmp_path)
    first, second = r["first"], r["second"]
    assert first["worst"] == second["worst"] == FMI_OK and first["before"] and second["before"], r
    assert not second["after"], r      # the first copy of a process stays (pinned by pythonfmu's C++)


def _site_packages():
    import site
    return os.pathsep.join(p for p in site.getsitepackages() if os.path.isdir(p))


def test_a_host_without_python_runs_the_fmu_without_ld_preload(hostile_fmus, tmp_path):
    cc = c_compiler("builds the C host")
    try:
        shim_build.libpython_path()
    except FileNotFoundError as exc:   # a static interpreter: nothing a C host could embed
        pytest.skip(str(exc))
    from fmpy import extract, read_model_description
    host = tmp_path / "fmu_c_host"
    subprocess.run([cc, "-O1", "-o", str(host), str(ROOT / "tests" / "fmu_c_host.c"), "-ldl"], check=True)
    fmu = hostile_fmus["TruckCrane"]
    md = read_model_description(str(fmu))
    vr = next(v.valueReference for v in md.modelVariables if v.name == "rope.force")
    unzipped = Path(extract(str(fmu)))
    # the environment of a C program: no LD_PRELOAD; PYTHONPATH names where numpy is,
    # as docs/fmu.md tells users of such hosts (needed for a virtual environment)
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}
    env["PYTHONPATH"] = _site_packages()
    proc = subprocess.run([str(host), str(unzipped / "binaries/linux64/TruckCrane.so"),
                           (unzipped / "resources").as_uri(), md.guid, str(vr), "1.0", "0.01"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    t, value = (float(x.split("=")[1]) for x in proc.stdout.split())
    assert t == 1.0 and value == pytest.approx(_fmpy_rope_force(fmu), rel=1e-12), value
    assert 2.5e4 < value < 4e4, value      # the default 3 t load hangs on the rope


def _fmpy_rope_force(fmu, stop=1.0):
    """rope.force at ``stop`` of the same run in a Python host (fmpy, in its own process)."""
    code = ("import sys; from fmpy import simulate_fmu; r = simulate_fmu(sys.argv[1], stop_time=float(sys.argv[2]), "
            "step_size=0.01, output_interval=0.01, output=['rope.force']); print(repr(float(r['rope.force'][-1])))")
    ref = subprocess.run([sys.executable, "-c", code, str(fmu), repr(stop)], capture_output=True, text=True,
                         check=True)
    return float(ref.stdout)


def test_libcosim_without_python_runs_the_fmu_without_ld_preload(hostile_fmus, tmp_path):
    # libcosimc, the C library in the libcosimpy wheel, driven by a C program
    libcosimpy = need_module("libcosimpy", "its wheel carries libcosimc (needs libatomic1)")
    cc = c_compiler("builds the C host")
    from fmpy import read_model_description
    library = Path(libcosimpy.__file__).parent / "libcosimc" / "libcosimc.so"
    host = tmp_path / "cosim_c_host"
    subprocess.run([cc, "-O1", "-o", str(host), str(ROOT / "tests" / "cosim_c_host.c"), "-ldl"], check=True)
    fmu = hostile_fmus["TruckCrane"]
    vr = next(v.valueReference for v in read_model_description(str(fmu)).modelVariables if v.name == "rope.force")
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}
    env["PYTHONPATH"] = _site_packages()
    proc = subprocess.run([str(host), str(library), str(fmu), str(vr)], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (line,) = [x for x in proc.stdout.splitlines() if x.startswith("value=")]   # libcosim logs to stdout too
    assert float(line.split("=")[1]) == pytest.approx(_fmpy_rope_force(fmu), rel=1e-12), line


def test_the_ecos_command_preloads_nothing_for_ssp_packages_of_shimmed_fmus(hostile_fmus, tmp_path):
    from crane_fmi.ecos_command import needs_preload
    packages = sorted(hostile_fmus["TruckCrane"].parent.glob("*.ssp"))
    assert len(packages) == 3
    shimmed = shim_build.compiler("linux64") is not None
    assert [needs_preload(p) for p in packages] == [not shimmed] * 3
    (tmp_path / "broken.ssp").write_bytes(b"not a zip")
    assert needs_preload(tmp_path / "broken.ssp")      # let Ecos say what is wrong, with libpython there


def test_the_ecos_command_line_runs_the_fmu_without_ld_preload(hostile_fmus, tmp_path):
    need_module("ecospy", "Ecos (needs Debian's libtbb12)")
    from crane_fmi.ecos_command import ecos_command
    argv, env = ecos_command(hostile_fmus["TruckCrane"], stop_time=0.5, step_size=0.01)
    assert "LD_PRELOAD" not in env
    clean = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH")}
    proc = subprocess.run(argv, env={**clean, **env}, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    rows = (tmp_path / "TruckCrane.csv").read_text().splitlines()
    assert len(rows) >= 50 and rows[-1].split(",")[1].strip() in ("0.49", "0.5")


def _win64_shim(hostile_fmus, tmp_path):
    tools.mingw_compiler("builds the win64 shim")
    need_tool("x86_64-w64-mingw32-objdump", why="reads the win64 shim's exports")
    with zipfile.ZipFile(hostile_fmus["TruckCrane"]) as zf:
        zf.extractall(tmp_path / "fmu")
    return tmp_path / "fmu" / "binaries" / "win64" / "TruckCrane.dll"


def test_the_win64_shim_exports_every_fmi2_function_and_needs_only_system_dlls(hostile_fmus, tmp_path):
    dll = _win64_shim(hostile_fmus, tmp_path)
    info = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True, text=True,
                          check=True).stdout
    assert "file format pei-x86-64" in info
    exported = set(re.findall(r"^\s+\[\s*\d+\]\s+(\w+)\s*$", info, re.M))
    # and the slave's SlaveStatus (crane_fmi.fast_path.shim_slave_status)
    assert exported == set(FMI2_FUNCTIONS) | {"crane_shim_slave_status"}, exported ^ set(FMI2_FUNCTIONS)
    imported = {n.lower() for n in re.findall(r"DLL Name: (\S+)", info)}
    assert imported == {"kernel32.dll", "msvcrt.dll"}, imported     # pythonfmu's DLL is loaded at run time


def test_the_win64_shim_under_wine_checks_the_guid_and_reports_a_missing_python(hostile_fmus, tmp_path):
    dll = _win64_shim(hostile_fmus, tmp_path)
    wine = tools.wine("runs the win64 shim")
    from fmpy import read_model_description
    exe = tmp_path / "win64_shim_host.exe"
    subprocess.run([tools.mingw_compiler(), "-O1", "-std=gnu99", "-I", str(ROOT / "fmu_src/crane_fmi/shim_src"),
                    "-o", str(exe), str(ROOT / "tests/win64_shim_host.c")], check=True)
    guid = read_model_description(str(hostile_fmus["TruckCrane"])).guid
    windows_path = "Z:" + str(dll).replace("/", "\\")
    proc = subprocess.run([wine, str(exe), windows_path, "file:///C:/nowhere/resources", guid],
                          capture_output=True, text=True, timeout=120, env=dict(os.environ, WINEDEBUG="-all"))
    lines = proc.stdout.splitlines()
    assert proc.returncode == 0, proc.stdout + proc.stderr[-2000:]
    assert lines[:3] == ["exports missing: 0", "version: 2.0",
                         f"log 3: fmi2Instantiate: GUID not-this-fmu does not match this FMU's {guid}"], lines
    assert lines[3] == "wrong guid: NULL"
    # no Windows Python in wine: pythonfmu's DLL cannot load (python3.dll), said, no crash
    assert lines[4].startswith("log 3: fmi2Instantiate: cannot load pythonfmu-export.dll beside this DLL "
                               "(Windows error 126"), lines
    assert lines[5:] == ["own guid: NULL", "step without instance: 3"], lines
