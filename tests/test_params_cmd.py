"""`truck-crane params [PATTERN]`: name, value, unit, range and description of every
parameter, as the table file ad16.toml states them (issue 25 item 15)."""
import math
import tomllib
from pathlib import Path

import pytest

from crane_cosim import cli

ROOT = Path(__file__).resolve().parent.parent
AD16 = tomllib.loads((ROOT / "fmu_src/truck_crane/data/ad16.toml").read_text())
ENTRIES = {f"{group}.{key}": e for group, keys in AD16.items() for key, e in keys.items()}


def params(capsys, *args):
    status = cli.main(["params", *args])
    captured = capsys.readouterr()
    return status, captured.out.splitlines(), captured.err


def rows(lines):
    """{name: [value, unit, range, description]} of the printed table (columns split on 2+ blanks)."""
    import re
    head, *body = lines
    assert head.split() == ["name", "value", "unit", "range", "description"]
    cut = [head.index(c) for c in ("value", "unit", "range", "description")]
    out = {}
    for line in body:
        cells = [line[:cut[0]], line[cut[0]:cut[1]], line[cut[1]:cut[2]], line[cut[2]:cut[3]], line[cut[3]:]]
        out[cells[0].strip()] = [re.sub(r"\s+$", "", c.strip()) for c in cells[1:]]
    return out


def test_every_parameter_of_the_table_file_is_listed_with_its_value_unit_and_range(capsys):
    status, lines, _ = params(capsys)
    got = rows(lines)
    assert status == 0 and set(got) == set(ENTRIES)
    for name, e in ENTRIES.items():
        value, unit, rng, description = got[name]
        assert math.isclose(float(value), e["value"], rel_tol=1e-5), name
        lo, hi = (float(x) for x in rng.strip("[]").split(","))
        assert math.isclose(lo, e["min"], rel_tol=1e-5) and math.isclose(hi, e["max"], rel_tol=1e-5), name
        if e.get("type", "Real") == "Real" and e["unit"] != "1":
            assert unit == e["unit"], name
        assert description.rstrip(".") == e["description"].strip().rstrip("."), name


def test_a_pattern_is_part_of_a_name_or_a_glob(capsys):
    _, lines, _ = params(capsys, "EI_")
    assert set(rows(lines)) == {n for n in ENTRIES if "EI_" in n}
    _, lines, _ = params(capsys, "boom.EI*")
    assert set(rows(lines)) == {"boom.EI_vertical", "boom.EI_horizontal"}
    _, lines, _ = params(capsys, "LOAD.MASS")
    assert "load.mass" in rows(lines)


def test_inputs_are_what_a_scenario_commands_accepts(capsys):
    from crane_cosim.scenario_files import parse_scenario
    status, lines, _ = params(capsys, "--kind", "input")
    names = [line.split()[0] for line in lines[1:]]
    assert status == 0 and len(names) >= 10
    for name in names:           # each one a scenario file takes as a command
        parse_scenario({"name": "x", "duration": 0.1, "commands": {name: 0.0}})


def test_no_match_is_one_line_exit_2_with_the_closest_names(capsys):
    status, lines, err = params(capsys, "lod.mass")
    assert status == 2 and lines == []
    assert err.count("\n") == 1 and err.startswith("error: params 'lod.mass': no TruckCrane parameter matches")
    assert "did you mean load.mass" in err


@pytest.mark.parametrize("fmu, name", [("LuffHydraulics", "cylinder.bore_diameter"),
                                       ("CraneController", None)])
def test_the_helper_fmus_parameters_too(fmu, name, capsys):
    status, lines, _ = params(capsys, "--fmu", fmu)
    assert status == 0 and len(lines) > 2
    if name:
        assert name in rows(lines)
