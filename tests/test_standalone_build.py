"""The standalone FMUs as built: what the archives hold, what the binaries need, the
model description against the pythonfmu one, a rebuild from sources/ with fmpy's
CMake build, C hosts without Python (linux64, and win64 under wine), and the
``truck-crane build`` hook."""
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from lxml import etree

from crane_standalone import builder, config_header
from crane_standalone.specs import STANDALONE_FMUS
import tools
from standalone_fixtures import DRIVER, HELPERS, ROOT, flavours, records  # noqa: F401  (fixture)

FMI2_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
    "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
    "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus"}
MODEL_SOURCES = {"LuffHydraulics": "luff_hydraulics.c", "CraneController": "crane_controller.c"}
LAYER = ["fmu_layer.c", "fmu_layer_config.h", "fmu_model.h", "fmu_registry.c", "fmu_registry.h", "fmu_state.c",
         "fmu_state.h", "fmu_text.c", "fmu_text.h"]


def _extract(fmu, into):
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(into)
    return into


@pytest.mark.parametrize("name", HELPERS)
def test_the_archive_holds_the_binaries_and_complete_sources_and_no_python(flavours, name):
    fmu = flavours["standalone"][name]
    names = sorted(zipfile.ZipFile(fmu).namelist())
    expected = sorted(["modelDescription.xml", f"binaries/linux64/{name}.so", f"binaries/win64/{name}.dll",
                       f"sources/{name}_config.h", f"sources/{MODEL_SOURCES[name]}"] + [f"sources/{f}" for f in LAYER])
    assert names == expected
    md = read_model_description(str(fmu))
    listed = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert sorted(listed) == sorted(n[len("sources/"):] for n in names if n.endswith(".c"))
    assert not any(n.endswith((".py", ".pyc")) or "python" in n.lower() for n in names)


@pytest.mark.parametrize("name", HELPERS)
def test_the_binaries_need_only_the_c_library_and_export_the_fmi2_functions(flavours, name, tmp_path):
    _extract(flavours["standalone"][name], tmp_path)
    so, dll = tmp_path / f"binaries/linux64/{name}.so", tmp_path / f"binaries/win64/{name}.dll"
    needed = builder.dependencies("linux64", so)
    assert "libc.so.6" in needed and set(needed) <= {"libc.so.6", "libm.so.6"}, needed  # libm where it calls it
    assert sorted(d.lower() for d in builder.dependencies("win64", dll)) == ["kernel32.dll", "msvcrt.dll"]
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    assert {line.split()[-1] for line in nm.splitlines() if " T " in line} == FMI2_FUNCTIONS
    objdump = tools.need_tool("x86_64-w64-mingw32-objdump", "objdump", why="reads the DLL's exports")
    info = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    assert set(re.findall(r"^\s+\[\s*\d+\]\s+(\w+)\s*$", info, re.M)) == FMI2_FUNCTIONS


def _sections(fmu):
    root = etree.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    return root, {tag: etree.tostring(root.find(tag), method="c14n") for tag in (
        "UnitDefinitions", "TypeDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables",
        "ModelStructure")}


@pytest.mark.parametrize("name", HELPERS)
def test_the_model_description_is_the_pythonfmu_one_but_guid_tool_and_sources(flavours, name):
    py_root, py = _sections(flavours["pythonfmu"][name])
    sa_root, sa = _sections(flavours["standalone"][name])
    assert sa == py                     # names, references, causality, units, starts, ranges, structure
    assert sa_root.get("modelName") == py_root.get("modelName") == name
    assert sa_root.get("description") == py_root.get("description")
    assert sa_root.get("guid") != py_root.get("guid")
    cosim = sa_root.find("CoSimulation")
    assert "needsExecutionTool" not in cosim.attrib and py_root.find("CoSimulation").get("needsExecutionTool") == "true"
    assert {k: v for k, v in cosim.attrib.items()} == {
        k: v for k, v in py_root.find("CoSimulation").attrib.items() if k != "needsExecutionTool"}
    assert validate_fmu(str(flavours["standalone"][name])) == []


def test_the_guid_follows_the_table_and_the_sources():
    spec = STANDALONE_FMUS["LuffHydraulics"]
    table, files = spec.variable_table(), builder.source_files(spec)
    guid = builder.guid_for(spec, table, files)
    assert guid == builder.guid_for(spec, table, dict(files))
    changed = dict(files, **{"fmu_layer.c": files["fmu_layer.c"] + b"\n"})
    assert builder.guid_for(spec, table, changed) != guid
    assert builder.guid_for(spec._replace(description="other"), table, files) != guid


@pytest.mark.parametrize("name", HELPERS)
def test_the_config_header_names_every_value_reference_of_the_table(name):
    spec = STANDALONE_FMUS[name]
    table = spec.variable_table()
    text = config_header.render(table, name, "guid")
    macros = dict(re.findall(r"#define (VR_\w+) (\d+)u", text))
    assert {m: int(v) for m, v in macros.items()} == {config_header.c_identifier(v.name): i
                                                     for i, v in enumerate(table)}
    rows = re.findall(r'\{"([^"]+)", (FMU_\w+), (FMU_\w+), (FMU_\w+), ([^,]+),', text)
    assert [(r[0], r[1], r[2], r[3]) for r in rows] == [
        (v.name, f"FMU_{v.type.upper()}", f"FMU_{v.causality.upper()}", f"FMU_{v.variability.upper()}")
        for v in table]
    assert [float(r[4]) for r in rows] == [float(v.start) for v in table]


def _scenario_cases(name):
    """Short runs touching every output (the first test case of each FMU's own tests)."""
    if name == "LuffHydraulics":
        return [{"name": "open", "parameters": {"valve.command": 0.6, "cylinder.velocity": 0.02,
                                                "cylinder.initial_force": 1e5}, "steps": [[1e-3, {}]] * 200}]
    return [{"name": "limiter", "parameters": {"hoist.profile_v2": 0.5, "S3.force": 5e3, "S0.force": 1e5,
                                               "S1.force": 1e5, "S2.force": 1e5, "luff.profile_v3": 0.4},
             "steps": [[0.01, {}]] * 200}]


def _driver_outputs(fmu, cases, cwd):
    path = Path(cwd) / "cases.json"
    path.write_text(json.dumps(cases))
    proc = subprocess.run([sys.executable, str(DRIVER), "cases", str(fmu), str(path)], capture_output=True,
                          text=True, cwd=cwd, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return [r["outputs"] for r in records(proc.stdout)]


@pytest.mark.parametrize("name", ["LuffHydraulics"])     # (the one with libm calls; a CMake run takes seconds)
def test_a_rebuild_from_the_sources_with_fmpys_cmake_build_gives_the_same_outputs(flavours, name, tmp_path):
    tools.need_tool("cmake", why="fmpy's build_platform_binary runs it")
    from fmpy.build import build_platform_binary
    fmu = flavours["standalone"][name]
    unzipped = _extract(fmu, tmp_path / "fmu")
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(str(unzipped), str(tmp_path / "build"))
    rebuilt = unzipped / "binaries" / "linux64" / f"{name}.so"
    assert rebuilt.is_file()
    repacked = tmp_path / f"{name}.fmu"
    shutil.make_archive(str(repacked.with_suffix("")), "zip", unzipped)
    shutil.move(str(repacked.with_suffix(".zip")), repacked)
    cases = _scenario_cases(name)
    assert _driver_outputs(repacked, cases, tmp_path) == _driver_outputs(fmu, cases, tmp_path)


def _c_host_args(name, md):
    vr = {v.name: v.valueReference for v in md.modelVariables}
    case = _scenario_cases(name)[0]
    sets = [f"{vr[n]}={v!r}" for n, v in case["parameters"].items()]
    outs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return case, [str(len(case["steps"])), repr(case["steps"][0][0]), *sets, "--", *outs]


def _fmpy_rows(fmu, case, cwd):
    """The driver's outputs of the case (Real outputs), one row per step."""
    rows = _driver_outputs(fmu, [case], cwd)[0][1:]
    n_real = sum(1 for v in read_model_description(str(fmu)).modelVariables
                 if v.causality == "output" and v.type == "Real")
    return [row[:n_real] for row in rows]


@pytest.mark.parametrize("name", HELPERS)
def test_a_c_host_without_python_runs_the_fmu(flavours, name, tmp_path):
    from tools import c_compiler
    fmu = flavours["standalone"][name]
    md = read_model_description(str(fmu))
    unzipped = _extract(fmu, tmp_path / "fmu")
    host = tmp_path / "c_host"
    subprocess.run([c_compiler(), "-O1", "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(builder.fmi_headers()),
                    "-o", str(host), str(ROOT / "tests" / "standalone_c_host.c"), "-ldl"], check=True)
    case, args = _c_host_args(name, md)
    clean = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_"))}
    proc = subprocess.run([str(host), str(unzipped / f"binaries/linux64/{name}.so"), md.guid, *args],
                          capture_output=True, text=True, env=clean, timeout=60)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert lines[0] == "libpython: no"
    rows = [[float(x) for x in line.split()[1:]] for line in lines[1:]]
    assert rows == _fmpy_rows(fmu, case, tmp_path)      # the same binary: the same numbers


def test_the_win64_dlls_run_in_a_c_host_under_wine(flavours, tmp_path):
    mingw = tools.mingw_compiler("builds the win64 C host")
    # without wine, the DLLs' imports were still checked with objdump: KERNEL32 and msvcrt only
    wine = tools.wine("runs the win64 DLLs in a C host")
    exe = tmp_path / "c_host.exe"
    subprocess.run([mingw, "-O1", "-std=c99", "-Wall", "-Wextra", "-Werror", "-I",
                    str(builder.fmi_headers()), "-o", str(exe), str(ROOT / "tests" / "standalone_c_host.c")],
                   check=True)
    for name in HELPERS:
        fmu = flavours["standalone"][name]
        md = read_model_description(str(fmu))
        unzipped = _extract(fmu, tmp_path / name)
        case, args = _c_host_args(name, md)
        dll = "Z:" + str(unzipped / f"binaries/win64/{name}.dll").replace("/", "\\")
        proc = subprocess.run([wine, str(exe), dll, md.guid, *args], capture_output=True, text=True, timeout=180,
                              env=dict(os.environ, WINEDEBUG="-all"))
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        lines = proc.stdout.splitlines()
        assert lines[0] == "libpython: n/a"
        rows = [[float(x) for x in line.split()[1:]] for line in lines[1:]]
        linux = _fmpy_rows(fmu, case, tmp_path)
        assert len(rows) == len(linux)
        scale = [max(abs(r[j]) for r in linux) or 1.0 for j in range(len(linux[0]))]
        worst = max(abs(a - b) / s for ra, rb in zip(rows, linux) for a, b, s in zip(ra, rb, scale))
        print(f"\n{name}: win64 under wine against linux64: worst deviation over scale {worst:.3g}")
        assert worst <= 1e-9          # msvcrt's and glibc's libm may round differently


def test_truck_crane_build_writes_the_standalone_fmu_beside_the_pythonfmu_one(tmp_path, capsys):
    from crane_cosim import cli
    assert cli.main(["build", "--dest", str(tmp_path), "--only", "CraneController"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split(" (")[0] for line in out] == [
        f"built {tmp_path / 'CraneController.fmu'}", f"built {tmp_path / 'standalone' / 'CraneController.fmu'}"]
    assert read_model_description(str(tmp_path / "CraneController.fmu")).coSimulation.needsExecutionTool
    assert not read_model_description(str(tmp_path / "standalone" / "CraneController.fmu")).coSimulation.needsExecutionTool
    assert [p.name for p in (tmp_path / "standalone").iterdir()] == ["CraneController.fmu"]


def test_an_ssp_package_is_built_standalone_once_every_fmu_it_carries_has_a_spec():
    from crane_cosim import build, ssp_packages
    from crane_standalone.specs import systems_available
    carried = {s: ssp_packages.system_fmus(s) for s in build.SYSTEMS}
    assert all("TruckCrane" in names and "CraneController" in names for names in carried.values())
    assert systems_available(carried) == ([] if "TruckCrane" not in STANDALONE_FMUS else list(carried))
    assert systems_available({"helpers only": ["LuffHydraulics", "CraneController"], "other": ["NoSuch"]}) == [
        "helpers only"]
