"""`truck-crane build` without mingw-w64: one line says what the FMUs carry for win64,
the build steps' own warnings only with -v (issue 25 item 12)."""
import os
import subprocess
import sys
import zipfile
from pathlib import Path

from crane_cosim import build

ROOT = Path(__file__).resolve().parent.parent
SHIM_WARNING = ("warning: no compiler for the win64 shim of LuffHydraulics (linux64: gcc on x86-64 Linux; "
                "win64: x86_64-w64-mingw32-gcc): its win64 binary is pythonfmu's own")


def fake_fmu(path: Path, names) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w") as zf:
        for name in names:
            zf.writestr(name, "abc123\n" if name.endswith("source_hash.txt") else "")
    return path


def full_set(folder: Path) -> list:
    native = "resources/truck_crane/_native/"
    return [
        fake_fmu(folder / "TruckCrane.fmu", ["binaries/win64/TruckCrane.dll", "binaries/win64/pythonfmu-export.dll",
                                             native + "source_hash.txt", native + "libcrane_eom-win_amd64-abc123.dll"]),
        fake_fmu(folder / "LuffHydraulics.fmu", ["binaries/win64/LuffHydraulics.dll",
                                                 "binaries/win64/pythonfmu-export.dll"]),
        fake_fmu(folder / "standalone" / "TruckCrane.fmu", ["binaries/win64/TruckCrane.dll"]),
    ]


def test_nothing_to_say_when_every_fmu_has_its_win64_parts(tmp_path):
    assert build.win64_summary(full_set(tmp_path), mingw_found=True) is None


def test_the_line_names_each_fmu_and_what_it_lacks(tmp_path):
    native = "resources/truck_crane/_native/"
    built = [
        # pythonfmu's own win64 library (no shim), a win64 kernel of other sources only
        fake_fmu(tmp_path / "TruckCrane.fmu", ["binaries/win64/TruckCrane.dll", native + "source_hash.txt",
                                               native + "libcrane_eom-win_amd64-0ther0.dll"]),
        fake_fmu(tmp_path / "LuffHydraulics.fmu", ["binaries/win64/LuffHydraulics.dll",
                                                   "binaries/win64/pythonfmu-export.dll"]),
        fake_fmu(tmp_path / "standalone" / "TruckCrane.fmu", ["binaries/linux64/TruckCrane.so"]),
        tmp_path / "tyres.ssp",
    ]
    line = build.win64_summary(built, mingw_found=False)
    assert line.startswith("win64 (no x86_64-w64-mingw32-gcc): ") and line.endswith("(details: -v)")
    assert "\n" not in line and "LD_PRELOAD" not in line
    assert "TruckCrane.fmu carries pythonfmu's own win64 library" in line
    assert "TruckCrane.fmu runs the Python kernels on Windows" in line
    assert "standalone/TruckCrane.fmu carries no win64 binary" in line
    assert "LuffHydraulics" not in line and "tyres" not in line
    assert "the win64 compile failed" in build.win64_summary(built, mingw_found=True)


def test_win64_warnings_are_kept_for_the_line_and_shown_with_verbose(capsys):
    for verbose in (False, True):
        notes = build.Win64Notes(verbose)
        with notes.from_stderr():
            print(SHIM_WARNING, file=sys.stderr)          # as crane_fmi.shim_build prints it
            print("warning: no compiler for the linux64 shim of X", file=sys.stderr)
            print("pythonfmu says something", file=sys.stderr)
        notes.warn("LuffHydraulics: no compiler for win64; the standalone FMU has no win64 binary")
        err = capsys.readouterr().err.splitlines()
        assert [n[:40] for n in notes.lines] == [SHIM_WARNING[:40], "warning: LuffHydraulics: no compiler for"]
        shown = ["warning: no compiler for the linux64 shim of X", "pythonfmu says something"]
        assert err == ([SHIM_WARNING, *shown, notes.lines[1]] if verbose else shown)


def test_build_without_mingw_prints_one_win64_line(tmp_path):
    # the cheapest real build: LuffHydraulics, pythonfmu and standalone (a few seconds)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "fmu_src"), MINGW_CC="no-such-x86_64-w64-mingw32-gcc")
    done = subprocess.run([sys.executable, "-m", "crane_cosim", "build", "--dest", str(tmp_path),
                           "--only", "LuffHydraulics"], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    err = done.stderr.strip().splitlines()
    assert len(err) == 1, done.stderr
    assert err[0].startswith("win64 (no x86_64-w64-mingw32-gcc): ") and "LD_PRELOAD" not in err[0]
    assert "LuffHydraulics.fmu carries pythonfmu's own win64 library" in err[0]
    assert "standalone/LuffHydraulics.fmu carries no win64 binary" in err[0]
    with zipfile.ZipFile(tmp_path / "standalone" / "LuffHydraulics.fmu") as zf:   # the line is true
        assert not [n for n in zf.namelist() if n.startswith("binaries/win64/")]
    with zipfile.ZipFile(tmp_path / "LuffHydraulics.fmu") as zf:
        assert "binaries/win64/pythonfmu-export.dll" not in zf.namelist()
    assert f"built {tmp_path / 'LuffHydraulics.fmu'}" in done.stdout
