"""Malformed command-line input: one ``error:`` line naming the problem, exit status 2,
never a traceback (each case calls the command line's ``main`` as the console does)."""
import math

import pytest

from cli_fixtures import crane_fmu  # noqa: F401  (session fixture)
from crane_cosim.cli import main

GOOD = 'name = "ok"\nduration = 0.1\noutput_interval = 0.01\n'


def _files(tmp_path, crane_fmu):
    f = {}
    f["utf16"] = tmp_path / "utf16.toml"
    f["utf16"].write_bytes(GOOD.encode("utf-16"))
    f["binary"] = tmp_path / "binary.toml"
    f["binary"].write_bytes(bytes(range(256)) * 4)
    f["empty"] = tmp_path / "empty.toml"
    f["empty"].write_text("")
    f["long"] = tmp_path / "long.toml"
    f["long"].write_text('name = "long"\nduration = 1e12\noutput_interval = 0.01\n')
    f["wind"] = tmp_path / "wind.toml"
    f["wind"].write_text(GOOD + '[commands]\n"wind.speed" = 1e300\n')
    f["good"] = tmp_path / "good.toml"
    f["good"].write_text(GOOD)
    f["empty_fmu"] = tmp_path / "empty.fmu"
    f["empty_fmu"].write_bytes(b"")
    f["zip_fmu"] = tmp_path / "other.fmu"
    import zipfile
    with zipfile.ZipFile(f["zip_fmu"], "w") as z:
        z.writestr("readme.txt", "not an FMU")
    f["a_file"] = tmp_path / "a_file"
    f["a_file"].write_text("x")
    f["grid_binary"] = tmp_path / "grid.toml"
    f["grid_binary"].write_bytes(b"\xff\xfe\x00grid")
    f["grid_empty"] = tmp_path / "grid_empty.toml"
    f["grid_empty"].write_text("")
    f["csv_binary"] = tmp_path / "result.csv"
    f["csv_binary"].write_bytes(b"\x00\xff\xfe" * 100)
    return f


CASES = {   # name -> (argv, expected words in the error line)
    "utf16 scenario": (["run", "{utf16}"], "UTF-8"),
    "binary scenario": (["run", "{binary}"], "UTF-8"),
    "empty scenario": (["run", "{empty}"], "empty"),
    "duration 1e12": (["run", "{long}"], "output rows"),
    "fmu empty file": (["run", "{good}", "--engine", "fmu", "--fmu", "{empty_fmu}"], "not an FMU"),
    "fmu a directory": (["run", "{good}", "--engine", "fmu", "--fmu", "{tmp}"], "not a file"),
    "fmu a zip": (["run", "{good}", "--engine", "fmu", "--fmu", "{zip_fmu}"], "not an FMU"),
    "fmu another FMU": (["run", "{good}", "--engine", "fmu", "--fmu", "{other_fmu}"], "not the TruckCrane"),
    "out a file": (["run", "{good}", "--out", "{a_file}"], "a file, not a folder"),
    "plot a directory": (["plot", "{tmp}"], "a directory"),
    "plot a binary file": (["plot", "{csv_binary}"], "result CSV"),
    "binary grid": (["sweep", "--grid", "{grid_binary}", "--serial"], "UTF-8"),
    "empty grid": (["sweep", "--grid", "{grid_empty}", "--serial"], "no [grid]"),
    "lift duration 0": (["sweep", "--serial", "--lift-duration", "0"], "--lift-duration"),
    "lift duration nan": (["sweep", "--serial", "--lift-duration", "nan"], "--lift-duration"),
    "workers 0": (["sweep", "--workers", "0"], "--workers"),
    "bogus scheduler": (["sweep", "--scheduler", "bogus://nowhere:1", "--boom-length", "10",
                         "--luff-deg", "40"], "--scheduler"),
    "sweep out a file": (["sweep", "--serial", "--out", "{a_file}"], "a file, not a folder"),
}


@pytest.fixture(scope="module")
def other_fmu(project_build):
    return project_build / "LuffHydraulics.fmu"


@pytest.mark.parametrize("case", list(CASES))
def test_malformed_input_is_one_error_line(tmp_path, crane_fmu, other_fmu, capsys, case):
    files = {k: str(v) for k, v in _files(tmp_path, crane_fmu).items()}
    files.update(tmp=str(tmp_path), other_fmu=str(other_fmu))
    argv, words = CASES[case]
    argv = [a.format(**files) for a in argv]
    if argv[0] == "sweep" and "--fmu" not in argv:
        argv += ["--fmu", str(crane_fmu)]
    status = main(argv + ["--out", str(tmp_path / "out")] if "--out" not in argv and argv[0] != "plot" else argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2, (status, err)
    assert len(err) == 1 and err[0].startswith("error:") and words in err[0], err


def test_wind_1e300_in_the_api_engine_is_one_line(tmp_path, crane_fmu, capsys):
    files = _files(tmp_path, crane_fmu)
    status = main(["run", str(files["wind"]), "--out", str(tmp_path / "out"), "--no-plots", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status in (1, 2) and len(err) == 1 and err[0].startswith("error:"), (status, err)
