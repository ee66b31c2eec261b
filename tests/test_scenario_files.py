"""Scenario TOML files: the shipped files are the Python scenarios; parsing and errors."""
from pathlib import Path

import pytest

from crane_cosim.scenario_files import ScenarioFileError, load_scenario, parse_scenario, scenario_to_toml
from truck_crane import scenarios
from truck_crane.api import Profile

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"


@pytest.mark.parametrize("name", sorted(scenarios.ALL))
def test_shipped_file_is_the_python_scenario(name):
    assert load_scenario(SCENARIO_DIR / f"{name}.toml") == scenarios.ALL[name]()


def test_every_shipped_file_is_a_python_scenario():
    assert sorted(p.stem for p in SCENARIO_DIR.glob("*.toml")) == sorted(scenarios.ALL)


def test_round_trip_of_tables_constants_and_pulses():
    import tomllib

    from truck_crane.api import Scenario
    s = Scenario("x", {"load.mass": 2500.0, "support.mode": 1},
                 {"hoist.speed_cmd": Profile((0.0, 1.0, 1.0, 2.0), (0.0, 0.0, 0.2, 0.2)),
                  "slew.speed_cmd": Profile.pulse(1.0, 3.0, 0.1, ramp=0.3), "wind.speed": 4.0},
                 duration=2.0, output_interval=0.05, description='quote " inside')
    assert parse_scenario(tomllib.loads(scenario_to_toml(s))) == s


def test_ramp_shorthand():
    s = parse_scenario({"commands": {"luff.speed_cmd": {"ramp": {"start": 1.0, "stop": 3.0, "from": 0.0, "to": -0.02}}}})
    p = s.commands["luff.speed_cmd"]
    assert p(0.0) == 0.0 and p(2.0) == pytest.approx(-0.01) and p(9.0) == -0.02


@pytest.mark.parametrize("data, message", [
    ({"commands": {"hoist.speed_cmd": {"times": [0, 2, 1], "values": [0, 1, 2]}}},
     'x.toml: commands."hoist.speed_cmd".times must be a list of increasing numbers'),
    ({"commands": {"hoist.speed_cmd": {"times": [0, 1], "values": [0]}}},
     'commands."hoist.speed_cmd".values must have as many entries as times (2), got 1'),
    ({"commands": {"hoist.speed": 1.0}}, 'commands."hoist.speed" is not an input of the model'),
    ({"commands": {"hoist.speed_cmd": {"pulse": {"start": 1.0, "value": 0.2}}}},
     'commands."hoist.speed_cmd".pulse.stop is missing'),
    ({"parameters": {"load.mas": 1.0}}, 'parameters."load.mas" is not a parameter of the model'),
    ({"parameters": {"load.mass": "heavy"}}, 'parameters."load.mass" must be a number'),
    ({"duration": 1.005, "output_interval": 0.01}, "duration must be a whole multiple of output_interval"),
    ({"durration": 1.0}, "durration is not a scenario key"),
])
def test_errors_name_the_key(data, message):
    with pytest.raises(ScenarioFileError) as info:
        parse_scenario(data, "x.toml")
    assert message in str(info.value) and "\n" not in str(info.value)
