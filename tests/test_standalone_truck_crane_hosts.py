"""The standalone TruckCrane FMU in hosts without Python: a C host (no libpython in
/proc/self/maps; its state round trips under valgrind memcheck), libcosim's C library
driven by a C program, the Ecos CLI (a preloaded probe reads its maps), the win64 DLL in
a mingw-built C host under wine; and a linux64 binary rebuilt from the FMU's sources/
with fmpy's CMake build. Every run is compared with the same case through fmpy."""
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from crane_standalone import builder
from standalone_truck_crane_lib import DRIVER, TESTS, TOLERANCE, crane_fmus, flavour_dirs, records  # noqa: F401
from tools import c_compiler, mingw_compiler, need_module, need_tool, wine

#: the case every host runs: a 2 t load slewing, 100 steps of 10 ms
PARAMETERS = {"load.mass": 2000.0, "slew.speed_cmd": 0.1}
STEPS, H = 100, 0.01
#: outputs compared (all Real)
SIGNALS = ["q[11]", "q[13]", "q[14]", "qd[11]", "rope.force", "S0.force", "boom.tip.x", "boom.tip.y",
           "luff.cylinder_force_required", "energy.dissipated"]
#: what a process without Python holds: no libpython mapped, the FMU's binary mapped
NO_PYTHON = ["libpython: no", "fmu mapped: yes"]


def _extract(fmu, into: Path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(into)
    return into


def _vr(fmu):
    return {v.name: v.valueReference for v in read_model_description(str(fmu)).modelVariables}


def _no_python_env():
    return {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_"))}


def _fmpy_rows(fmu, cwd: Path, steps=STEPS) -> np.ndarray:
    """SIGNALS after each step of the case, through fmpy (the driver, a subprocess)."""
    from truck_crane.signals import OUTPUTS
    cwd.mkdir(parents=True, exist_ok=True)
    (cwd / "case.json").write_text(json.dumps([{"name": "host", "parameters": PARAMETERS,
                                                "steps": [[H, {}]] * steps}]))
    proc = subprocess.run([sys.executable, str(DRIVER), "cases", str(fmu), str(cwd / "case.json"),
                           str(cwd / "case.npz")], capture_output=True, text=True, cwd=cwd, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert len(records(proc.stdout)) == 1
    index = [[s.name for s in OUTPUTS].index(n) for n in SIGNALS]
    with np.load(cwd / "case.npz") as data:
        return data["case0"][1:, index]


def _host_args(fmu):
    vr = _vr(fmu)
    return [f"{vr[n]}={v!r}" for n, v in PARAMETERS.items()] + ["--"] + [str(vr[n]) for n in SIGNALS]


def _c_host(tmp_path, compiler, exe="c_host"):
    out = tmp_path / exe
    libs = [] if exe.endswith(".exe") else ["-ldl"]
    subprocess.run([compiler, "-O1", "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(builder.fmi_headers()),
                    "-o", str(out), str(TESTS / "standalone_truck_crane_host.c"), *libs], check=True)
    return out


def _rows(lines):
    return np.array([[float(x) for x in line.split()[1:]] for line in lines if line[:1].isdigit()])


def test_a_c_host_without_python_runs_the_fmu_as_fmpy_does(crane_fmus, tmp_path):
    fmu = crane_fmus["standalone"]
    host = _c_host(tmp_path, c_compiler("the C host"))
    so = _extract(fmu, tmp_path / "fmu") / "binaries" / "linux64" / "TruckCrane.so"
    guid = read_model_description(str(fmu)).guid
    proc = subprocess.run([str(host), "run", str(so), guid, str(STEPS), repr(H), *_host_args(fmu)],
                          capture_output=True, text=True, env=_no_python_env(), timeout=60)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert lines[:2] == NO_PYTHON, lines[:2]
    rows = _rows(lines)
    assert rows.shape == (STEPS, len(SIGNALS))
    assert np.array_equal(rows, _fmpy_rows(fmu, tmp_path / "fmpy"))     # the same binary: the same bits


def test_the_c_host_round_trips_states_under_valgrind_memcheck(crane_fmus, tmp_path):
    valgrind = need_tool("valgrind", why="memcheck of the standalone TruckCrane")
    fmu = crane_fmus["standalone"]
    host = _c_host(tmp_path, c_compiler("the C host"))
    so = _extract(fmu, tmp_path / "fmu") / "binaries" / "linux64" / "TruckCrane.so"
    guid = read_model_description(str(fmu)).guid
    proc = subprocess.run([valgrind, "-q", "--error-exitcode=1", "--leak-check=full",
                           "--errors-for-leak-kinds=definite,indirect", "--track-origins=yes", str(host), "states",
                           str(so), guid, *_host_args(fmu)], capture_output=True, text=True,
                          env=_no_python_env(), timeout=300)
    # instantiate, initialize, 30 steps, get/serialize a state, 30 steps; the same 30
    # again from the state, from its bytes, and from them after reset with other start
    # values; free everything: no invalid access, no uninitialised value used, no leak
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    assert proc.stdout.splitlines() == NO_PYTHON + ["states identical 3 of 3"], proc.stdout
    assert proc.stderr == "", proc.stderr[-3000:]


def test_libcosim_runs_the_fmu_in_a_c_program_without_python(crane_fmus, tmp_path):
    libcosimpy = need_module("libcosimpy", "libcosim's C library (libcosimc) comes with it")
    library = Path(libcosimpy.__file__).parent / "libcosimc" / "libcosimc.so"
    fmu = crane_fmus["standalone"]
    host = tmp_path / "cosim_host"
    subprocess.run([c_compiler("the libcosim host"), "-O1", "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", str(host),
                    str(TESTS / "standalone_truck_crane_cosim_host.c"), "-ldl"], check=True)
    proc = subprocess.run([str(host), str(library), str(fmu), "TruckCrane.so", str(STEPS), *_host_args(fmu)],
                          capture_output=True, text=True, env=_no_python_env(), cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    lines = [line for line in proc.stdout.splitlines() if line.startswith(("libpython", "fmu mapped", "value "))]
    assert lines[:2] == NO_PYTHON, proc.stdout[-2000:]
    values = np.array([float(line.split()[2]) for line in lines[2:]])
    reference = _fmpy_rows(fmu, tmp_path / "fmpy")
    assert len(values) == len(SIGNALS)
    assert np.all(np.abs(values - reference[-1]) <= 1e-12 * np.abs(reference).max(axis=0)), (values, reference[-1])


def _ecos(fmu, cwd: Path, probe: Path, extra_env=None):
    """Ecos CLI run of ``fmu`` (1 s at 10 ms) with the maps probe: (its CSV rows, the probe's lines)."""
    from crane_fmi.ecos_command import ecos_command
    cwd.mkdir(parents=True, exist_ok=True)
    argv, env = ecos_command(fmu, stop_time=1.0, step_size=H)
    run_env = dict(_no_python_env(), **(extra_env or {}), LD_PRELOAD=str(probe),
                   MAPS_PROBE_OUT=str(cwd / "maps.txt"), MAPS_PROBE_FMU="TruckCrane.so")
    proc = subprocess.run(argv, env=run_env, cwd=cwd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return (cwd / "TruckCrane.csv").read_text().splitlines(), (cwd / "maps.txt").read_text().splitlines()


def test_the_ecos_cli_runs_the_fmu_without_python_in_its_process(crane_fmus, tmp_path):
    need_module("ecospy", "the Ecos CLI comes with it")
    probe = tmp_path / "maps_probe.so"
    subprocess.run([c_compiler("the maps probe"), "-O1", "-std=c99", "-Wall", "-Wextra", "-Werror", "-shared",
                    "-fPIC", "-o", str(probe), str(TESTS / "standalone_truck_crane_maps_probe.c"), "-ldl"],
                   check=True)
    csv, maps = _ecos(crane_fmus["standalone"], tmp_path / "standalone", probe)
    # the Ecos process unloads the FMU's binary: mapped then, and no libpython ever
    assert "dlclose libpython no fmu yes" in maps and not any("libpython yes" in m for m in maps), maps
    # the probe sees libpython where there is one: the pythonfmu flavour in the same host
    from crane_fmi.ecos_command import ecos_command
    _, py_maps = _ecos(crane_fmus["pythonfmu"], tmp_path / "pythonfmu", probe,
                       ecos_command(crane_fmus["pythonfmu"])[1])
    assert "dlclose libpython yes fmu yes" in py_maps, py_maps
    header = [h.strip() for h in csv[0].split(",")]
    last = dict(zip(header, (x.strip() for x in csv[-1].split(","))))
    assert len(csv) >= STEPS + 1 and float(last[header[1]]) in (0.99, 1.0)
    # the defaults, 1 s: the values of fmpy's run of the same, as far as Ecos's CSV
    # writes them (printf "%f": six decimals)
    reference = _default_run(crane_fmus["standalone"], tmp_path / "fmpy")
    for name in ("rope.force", "q[13]", "q[14]", "S0.force", "boom.tip.z"):
        value = float(last[f"instance::{name}[REAL]"])
        assert abs(value - reference[name]) <= 5e-7 * (1 + 1e-9), (name, value, reference[name])


def _default_run(fmu, cwd: Path) -> dict:
    """{signal: value} after 100 steps of 10 ms from the defaults, through fmpy."""
    from truck_crane.signals import OUTPUTS
    cwd.mkdir(parents=True, exist_ok=True)
    (cwd / "case.json").write_text(json.dumps([{"name": "default", "steps": [[H, {}]] * STEPS}]))
    subprocess.run([sys.executable, str(DRIVER), "cases", str(fmu), str(cwd / "case.json"), str(cwd / "out.npz")],
                   check=True, capture_output=True, cwd=cwd, timeout=300)
    with np.load(cwd / "out.npz") as data:
        return dict(zip((s.name for s in OUTPUTS), data["case0"][-1]))


def test_the_win64_dll_runs_in_a_mingw_built_c_host_under_wine(crane_fmus, tmp_path):
    exe = _c_host(tmp_path, mingw_compiler("the win64 C host"), "c_host.exe")
    wine_program = wine("the win64 DLL in a C host")
    fmu = crane_fmus["standalone"]
    dll = _extract(fmu, tmp_path / "fmu") / "binaries" / "win64" / "TruckCrane.dll"
    guid = read_model_description(str(fmu)).guid
    proc = subprocess.run([wine_program, str(exe), "run", "Z:" + str(dll).replace("/", "\\"), guid, str(STEPS),
                           repr(H), *_host_args(fmu)], capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, WINEDEBUG="-all"))
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert lines[:2] == ["libpython: n/a", "fmu mapped: n/a"], lines[:2]
    rows, linux = _rows(lines), _fmpy_rows(fmu, tmp_path / "fmpy")
    assert rows.shape == linux.shape
    worst = float((np.abs(rows - linux) / np.abs(linux).max(axis=0)).max())
    print(f"\nTruckCrane win64 under wine against linux64: worst deviation over scale {worst:.3g}")
    assert worst <= TOLERANCE          # msvcrt's and glibc's libm may round differently


def test_a_rebuild_from_the_sources_with_fmpys_cmake_build_gives_the_same_outputs(crane_fmus, tmp_path,
                                                                                   monkeypatch):
    need_tool("cmake", why="fmpy's CMake build of the FMU's sources/")
    from fmpy.build import build_platform_binary
    fmu = crane_fmus["standalone"]
    unzipped = _extract(fmu, tmp_path / "fmu")
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "build").mkdir()
    monkeypatch.setenv("CMAKE_BUILD_PARALLEL_LEVEL", "2")
    build_platform_binary(str(unzipped), str(tmp_path / "build"))
    assert (unzipped / "binaries" / "linux64" / "TruckCrane.so").is_file()
    repacked = tmp_path / "TruckCrane.fmu"
    shutil.make_archive(str(repacked.with_suffix("")), "zip", unzipped)
    shutil.move(str(repacked.with_suffix(".zip")), repacked)
    assert np.array_equal(_fmpy_rows(repacked, tmp_path / "rebuilt"), _fmpy_rows(fmu, tmp_path / "shipped"))
