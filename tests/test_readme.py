"""The README's examples, run as a user runs them; docs that stand alone."""
import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from crane_cosim.scenario_files import parse_scenario
from crane_cosim.summary import summarize
from crane_cosim.sweep import grid_cases
from truck_crane import scenarios
from truck_crane.api import run_scenario

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def _section(text, heading):
    start = text.index(heading)
    end = text.find("\n## ", start + len(heading))
    return text[start:end if end > 0 else None]


def _blocks(text, lang):
    return re.findall(rf"```{lang}\n(.*?)```", text, re.S)


COMMANDS = [line for block in _blocks(_section(README, "## Commands"), "bash")
            for line in block.splitlines() if line.startswith("truck-crane ")]


def test_every_verb_has_an_example():
    verbs = {shlex.split(c)[1] for c in COMMANDS}
    from crane_cosim import cli
    assert verbs == set(cli.VERBS) | {"ssp"}       # ssp's own parser (crane_cosim.ssp)


def test_readme_examples_run_as_written(tmp_path):
    """Each example in order, in one folder, as a subprocess; dist/ there (TRUCK_CRANE_DIST)."""
    env = dict(os.environ, TRUCK_CRANE_DIST=str(tmp_path / "dist"),
               PYTHONPATH=os.pathsep.join([str(ROOT / "fmu_src"), os.environ.get("PYTHONPATH", "")]))
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    for command in COMMANDS:
        argv = shlex.split(command)[1:]
        done = subprocess.run([sys.executable, "-m", "crane_cosim", *argv, *(
            ["--no-progress"] if argv[0] in ("demo", "run", "sweep") else [])],
            cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, f"{command}\n{done.stdout}\n{done.stderr}"
        if argv[0] == "demo":
            summary = done.stdout
        if argv == ["build"]:       # quiet: one line per file built
            lines = done.stdout.splitlines()
            built = sorted([*(tmp_path / "dist").rglob("*.fmu"), *(tmp_path / "dist").rglob("*.ssp")])
            assert len(lines) == len(built) >= 6 and all(line.startswith("built ") for line in lines), done.stdout
    out = tmp_path / "out"
    assert (out / "result.csv").is_file() and (out / "result.gif").is_file()
    assert (out / "chart" / "chart.png").is_file() and (out / "sweep" / "sweep.csv").is_file()
    assert (tmp_path / "luff_hydraulics.csv").is_file()          # ssp run's default output
    assert len(list((tmp_path / "dist").glob("*.fmu"))) == 3 and len(list((tmp_path / "dist").glob("*.ssp"))) == 3
    # in a checkout, every file the examples wrote is ignored by git (dist/ is the checkout's)
    written = [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")
               if p.is_file() and p.parts[len(tmp_path.parts)] not in ("scenarios", "dist")]
    kept = subprocess.run(["git", "-C", str(ROOT), "check-ignore", "--no-index", "--verbose", "--non-matching",
                           *written], capture_output=True, text=True)
    untracked = [line.split("\t")[-1] for line in kept.stdout.splitlines() if line.startswith("::")]
    assert written and not untracked, f"the README's examples leave untracked files: {untracked}"
    # the README's summary is what the demo prints, numbers included
    assert _readme_summary() == [line for line in summary.splitlines() if line.startswith("  ")]


def _readme_summary() -> list[str]:
    return _blocks(_section(README, "### Reading the summary"), "")[0].splitlines()


def test_the_readme_summary_is_the_demo_lifts_summary():
    """The numbers quoted in the README are those of the demo's lift (paper Table 1 case 1),
    here run in-process; the example test above compares them with the demo's own output."""
    scenario = scenarios.table1_case(1)
    s = summarize(run_scenario(scenario), scenario.parameters)
    lines = ["  " + line for line in s.lines()]
    assert _readme_summary() == lines, "README.md, Reading the summary, should show:\n" + "\n".join(lines)
    # the prose under it quotes the pressure's excess over the allowable
    excess = round(100 * (s.peak_pad_pressure / s.allowable_pressure - 1))
    assert f"The default lift exceeds it by {excess} % under the rear pads" in " ".join(README.split()), excess
    assert s.peak_pad in ("S2", "S3")               # the rear pads


def test_readme_scenario_and_grid_formats_parse():
    scenario_toml, grid_toml = _blocks(_section(README, "## Commands"), "toml")
    scenario = parse_scenario(tomllib.loads(scenario_toml), "README")
    assert scenario.parameters["load.lift_case"] == 3 and "hoist.speed_cmd" in scenario.commands
    grid = tomllib.loads(grid_toml)
    assert len(grid_cases(grid["grid"], grid["fixed"])) == 12


def test_docs_stand_alone():
    """No link to material outside the repository, no development notes."""
    texts = {p: p.read_text() for p in [ROOT / "README.md", *(ROOT / "docs").glob("*.md"),
                                        *(ROOT / "fmu_src").rglob("*.py")]}
    for path, text in texts.items():
        for needle in ("crane-model.md", "../shared", "house-style", "search tool"):
            assert needle not in text, f"{path.relative_to(ROOT)} mentions {needle!r}"


def test_helper_fmu_docs_are_current():
    from crane_fmi.tables.helper_docs import DEFAULT_PATH, render
    text = DEFAULT_PATH.read_text()
    assert render(text) == text, "run: python -m crane_fmi.tables.helper_docs"
