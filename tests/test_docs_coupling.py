"""docs/coupling.md, the recipe for coupling the crane in a model of your own: every
variable it names is the FMU's, with the unit and direction it quotes; its typical
values are those of the shipped scenarios it names; its SSP system, packaged and run as
the recipe says, runs in the project runner, libcosim and Ecos alike."""
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from crane_cosim.scenario_files import parse_scenario
from crane_fmi.tables.crane_controller import TABLE as CONTROLLER
from crane_fmi.tables.truck_crane import TABLE as CRANE
from standalone_truck_crane_lib import flavour_dirs  # noqa: F401  (session fixture: the one build)
from truck_crane.api import run_scenario

ROOT = Path(__file__).resolve().parent.parent
DOC = (ROOT / "docs" / "coupling.md").read_text()
SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
DIRECTION = {"in": "input", "out": "output"}


def _table(heading_row: str) -> list[list[str]]:
    """The rows (cells stripped) of the Markdown table whose header row starts so."""
    start = DOC.index(heading_row)
    rows = []
    for line in DOC[start:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def _names(cell: str) -> list[str]:
    return re.findall(r"`([^`]+)`", cell)


def _unit(variable) -> str:
    return "(Boolean)" if variable.type == "Boolean" else variable.unit


def _files() -> dict[str, str]:
    """The recipe's files: a line naming `my_lift/FILE`, then its ```xml block."""
    return dict(re.findall(r"`my_lift/([\w.]+)`[^\n]*(?:\n[^\n`]+)*:\n\n```xml\n(.*?)```", DOC, re.S))


def test_the_signals_are_the_fmus_variables_with_their_units():
    rows = _table("| signal | FMU variable |")
    quoted = {name: (direction, unit) for _, names, direction, unit, _ in rows for name in _names(names)}
    assert len(quoted) == 11, quoted           # four commands, four support loads, rope, margin, tipped
    for name, (direction, unit) in quoted.items():
        variable = CRANE[name]
        assert (DIRECTION[direction], unit) == (variable.causality, _unit(variable)), (name, variable)


def _command_peak(scenario: str, name: str) -> float:
    commands = _scenario(scenario).commands
    values = np.asarray(commands[name].values)
    return float(values[np.argmax(np.abs(values))])


def _scenario(name: str):
    return parse_scenario(tomllib.loads((ROOT / "scenarios" / f"{name}.toml").read_text()), name)


def test_typical_commands_are_the_shipped_scenarios():
    for _, names, _, _, typical in _table("| signal | FMU variable |"):
        if "rad/s" in typical or "m/s" in typical:
            value, scenario = re.match(r"(-?[\d.]+) \S+ \(.*`(\w+)`\)", typical).groups()
            (name,) = _names(names)
            assert float(value) == round(_command_peak(scenario, name), len(value.split(".")[1])), (name, typical)


def _ranges(result) -> dict[str, str]:
    forces = np.array([result[f"S{i}.force"] for i in range(4)]) / 1e3
    rope = result["rope.force"] / 1e3
    margin = result["stability.margin"]
    return {"`S0.force` .. `S3.force`": f"{forces.min():.1f} to {forces.max():.1f} kN",
            "`rope.force`": f"{rope.min():.1f} to {rope.max():.1f} kN",
            "`stability.margin`": f"{margin.min():.2f} to {margin.max():.2f}",
            "`stability.tipped`": "true" if result["stability.tipped"].any() else "false"}


def test_typical_outputs_are_those_of_the_shipped_scenarios():
    header = next(line for line in DOC.splitlines() if line.startswith("| variable |"))
    scenarios = _names(header)
    assert scenarios == ["slew_90", "overload_liftoff"], header
    measured = [_ranges(run_scenario(_scenario(name))) for name in scenarios]
    for variable, *cells in _table("| variable |"):
        assert cells == [m[variable] for m in measured], (variable, cells, [m[variable] for m in measured])


def test_the_systems_connectors_are_the_fmus_variables():
    ssd = etree.fromstring(_files()["SystemStructure.ssd"].encode())
    tables = {"resources/TruckCrane.fmu": CRANE, "resources/CraneController.fmu": CONTROLLER}
    for component in ssd.iter(f"{SSD}Component"):
        table = tables[component.get("source")]
        for connector in component.iter(f"{SSD}Connector"):
            variable = table[connector.get("name")]
            (kind,) = connector
            assert connector.get("kind") == variable.causality, (connector.get("name"), variable)
            assert etree.QName(kind).localname == variable.type, (connector.get("name"), variable)
            assert kind.get("unit") == variable.unit, (connector.get("name"), kind.get("unit"), variable)


def _run(argv, cwd, env):
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{argv}\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    noise = [line for line in (done.stdout + done.stderr).splitlines() if re.search(r"warn|error|debug", line, re.I)]
    assert not noise, noise
    return done


def test_the_recipes_system_runs_as_written_in_every_engine(flavour_dirs, tmp_path):  # noqa: F811
    (tmp_path / "dist").symlink_to(flavour_dirs["pythonfmu"], target_is_directory=True)
    (tmp_path / "my_lift").mkdir()
    files = _files()
    assert sorted(files) == ["SystemStructure.ssd", "controller.ssv"], sorted(files)
    for name, text in files.items():
        (tmp_path / "my_lift" / name).write_text(text)
    (block,) = re.findall(r"```bash\n(.*?)```", DOC, re.S)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "fmu_src"), os.environ.get("PYTHONPATH", "")]))
    env.pop("TRUCK_CRANE_DIST", None)
    # the block as a user runs it, `truck-crane` being this checkout's command
    script = f'set -e\ntruck-crane() {{ "{sys.executable}" -m crane_cosim "$@"; }}\n' + block
    done = _run(["bash", "-c", script], tmp_path, env)
    assert "my_lift.csv" in done.stdout, done.stdout
    runner = np.genfromtxt(tmp_path / "my_lift.csv", delimiter=",", names=True, deletechars="")
    assert len(runner) == 1201 and {"Crane.stability.margin", "Crane.stability.tipped"} <= set(runner.dtype.names)
    assert runner["Crane.hoist.speed_cmd"].max() == pytest.approx(0.25)        # the controller drives the crane
    assert runner["Crane.slew.speed_cmd"].max() == pytest.approx(0.1)
    # libcosim and Ecos run the same archive to the same numbers
    for engine in ("libcosim", "ecos"):
        _run([sys.executable, "-m", "crane_cosim", "ssp", "run", "my_lift.ssp", "--engine", engine,
              "-o", f"{engine}.csv", "--no-progress"], tmp_path, env)
        other = np.genfromtxt(tmp_path / f"{engine}.csv", delimiter=",", names=True, deletechars="")
        for column in other.dtype.names:
            scale = max(np.abs(runner[column]).max(), 1e-30)
            assert np.abs(other[column] - runner[column]).max() <= 1e-9 * scale, (engine, column)
