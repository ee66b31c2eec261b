"""Build selection, shipped scenario names and the SSP runner's default output file."""
from pathlib import Path

import pytest

from crane_cosim import build, cli, shipped
from crane_cosim.ssp.command_line import default_output

ROOT = Path(__file__).resolve().parent.parent


def test_build_selects_everything_by_default():
    fmus, systems = build.select(None)
    assert fmus == ["TruckCrane", "LuffHydraulics", "CraneController"]
    assert set(systems) == {p.name for p in (ROOT / "ssp").iterdir() if (p / "SystemStructure.ssd").is_file()}


@pytest.mark.parametrize("names", [["NoSuch"], ["truckcrane"], ["TruckCrane", "tyre"]])
def test_build_unknown_name_is_an_error_exit_2(names, tmp_path, capsys):
    assert cli.main(["build", "--dest", str(tmp_path), "--only", *names]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: unknown name")
    assert list(tmp_path.iterdir()) == []           # nothing built
    if names == ["truckcrane"]:
        assert "did you mean 'TruckCrane'" in err[0]


def test_bare_scenario_name_is_the_shipped_file():
    assert cli._resolve_scenario_path("table1_case1") == ROOT / "scenarios" / "table1_case1.toml"
    with pytest.raises(cli.UsageError, match="shipped: .*table1_case3"):
        cli._resolve_scenario_path("table1_case9")


def test_shipped_data_in_a_checkout_is_the_repository_folders():
    assert shipped.in_checkout()
    assert shipped.scenario_dir() == ROOT / "scenarios" and shipped.ssp_source_dir() == ROOT / "ssp"


def test_ssp_run_default_output_is_system_csv_in_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert Path(default_output("dist/load_limiter.ssp")) == tmp_path / "load_limiter.csv"
    (tmp_path / "pkg").mkdir()
    assert Path(default_output(str(tmp_path / "pkg"))) == tmp_path / "pkg.csv"
