"""Scenario files: a :class:`truck_crane.api.Scenario` as TOML, read and written.

Format (all values SI)::

    name = "table1_case1"
    description = "Paper Table 1, lift case 1"
    duration = 10.0                 # simulated time [s]
    output_interval = 0.01          # communication / output interval [s]

    [parameters]                    # overrides of the AD-16 set (truck_crane.parameters)
    "load.mass" = 3000.0

    [commands]                      # inputs of truck_crane.signals.INPUTS
    "wind.speed" = 5.0              # a constant

    [commands."hoist.speed_cmd"]    # a table: piecewise linear, held beyond the ends
    times = [0.0, 0.5, 0.52, 4.0, 4.02]
    values = [0.0, 0.0, 0.25, 0.25, 0.0]

    [commands."slew.speed_cmd"]     # shorthand: 0, ramp to value at start, back at stop
    pulse = { start = 1.0, stop = 11.5, value = 0.157, ramp = 0.05 }

    [commands."luff.speed_cmd"]     # shorthand: linear ramp from `from` to `to`, then held
    ramp = { start = 1.0, stop = 3.0, from = 0.0, to = -0.03 }

A repeated time in ``times`` makes a step.  Malformed files raise
:class:`ScenarioFileError` whose message names the file, the key and what was expected.
"""
from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path

from truck_crane.api import Profile, Scenario
from truck_crane.parameters import PARAMETERS
from truck_crane.signals import INPUT_INDEX

__all__ = ["ScenarioFileError", "load_scenario", "parse_scenario", "scenario_to_toml", "write_scenario"]
#: most output rows a scenario may ask for (10 million rows of 80 numbers: 6.4 GB)
MAX_ROWS = 10_000_000

TOP_KEYS = ("name", "description", "duration", "output_interval", "parameters", "commands")
SHORTHANDS = {"pulse": ("start", "stop", "value"), "ramp": ("start", "stop", "from", "to")}


class ScenarioFileError(ValueError):
    """A scenario file that cannot be read: ``<file>: <key> must be <expectation>``."""


def _quote(name: str) -> str:
    return f'"{name}"' if "." in name or "[" in name else name


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


class _Reader:
    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, expected: str):
        raise ScenarioFileError(f"{self.source}: {key} {expected}")

    def number(self, key, value, positive=False):
        if not _is_number(value) or (positive and value <= 0):
            self.fail(key, "must be a positive number" if positive else "must be a number")
        return value

    def profile(self, key, spec):
        if _is_number(spec):
            return float(spec)
        if not isinstance(spec, dict):
            self.fail(key, "must be a number or a table with times/values, pulse or ramp")
        forms = [f for f in ("times", "pulse", "ramp") if f in spec]
        if len(forms) != 1:
            self.fail(key, "must have exactly one of times (with values), pulse or ramp")
        form = forms[0]
        allowed = {"times", "values"} if form == "times" else {form}
        for extra in sorted(set(spec) - allowed):
            self.fail(f"{key}.{extra}", f"is not a key here (expected: {', '.join(sorted(allowed))})")
        if form == "times":
            return self._table(key, spec)
        return self._shorthand(f"{key}.{form}", form, spec[form])

    def _table(self, key, spec):
        times, values = spec["times"], spec.get("values")
        if (not isinstance(times, list) or not times or not all(_is_number(t) for t in times)
                or any(b < a for a, b in zip(times, times[1:]))):
            self.fail(f"{key}.times", "must be a list of increasing numbers (a repeated time makes a step)")
        if not isinstance(values, list) or not all(_is_number(v) for v in values):
            self.fail(f"{key}.values", "must be a list of numbers")
        if len(values) != len(times):
            self.fail(f"{key}.values", f"must have as many entries as times ({len(times)}), got {len(values)}")
        return Profile(tuple(float(t) for t in times), tuple(float(v) for v in values))

    def _shorthand(self, key, form, spec):
        required = SHORTHANDS[form]
        allowed = set(required) | ({"ramp"} if form == "pulse" else set())
        if not isinstance(spec, dict):
            self.fail(key, f"must be an inline table {{{', '.join(f'{k} = ...' for k in required)}}}")
        for k in required:
            if k not in spec:
                self.fail(f"{key}.{k}", "is missing")
        for k in sorted(set(spec) - allowed):
            self.fail(f"{key}.{k}", f"is not a key here (expected: {', '.join(sorted(allowed))})")
        v = {k: self.number(f"{key}.{k}", spec[k]) for k in spec}
        if form == "pulse":
            ramp = v.get("ramp", 0.02)
            if ramp <= 0:
                self.fail(f"{key}.ramp", "must be a positive number")
            if not 0 <= v["start"] <= v["stop"]:
                self.fail(f"{key}.stop", "must not be before start (and start >= 0)")
            return Profile.pulse(float(v["start"]), float(v["stop"]), float(v["value"]), float(ramp))
        if not 0 <= v["start"] < v["stop"]:
            self.fail(f"{key}.stop", "must be after start (and start >= 0)")
        return Profile((float(v["start"]), float(v["stop"])), (float(v["from"]), float(v["to"])))


def parse_scenario(data: dict, source: str = "<scenario>") -> Scenario:
    """Scenario from the parsed TOML ``data``; ``source`` names it in error messages."""
    r = _Reader(source)
    for key in data:
        if key not in TOP_KEYS:
            r.fail(_quote(key), f"is not a scenario key (expected: {', '.join(TOP_KEYS)})")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        r.fail("name", "must be a string")
    description = data.get("description", "")
    if not isinstance(description, str):
        r.fail("description", "must be a string")
    duration = r.number("duration", data.get("duration", 10.0), positive=True)
    h = r.number("output_interval", data.get("output_interval", 0.01), positive=True)
    n = round(duration / h)
    if n < 1 or not math.isclose(n * h, duration, rel_tol=1e-9, abs_tol=1e-12):
        r.fail("duration", f"must be a whole multiple of output_interval ({h:g} s), got {duration:g}")
    if n > MAX_ROWS:          # the result is held in memory and written as a CSV
        r.fail("duration", f"gives {n:.3g} output rows at output_interval {h:g} s; at most {MAX_ROWS:.0e}")

    parameters = data.get("parameters", {})
    if not isinstance(parameters, dict):
        r.fail("parameters", "must be a table of parameter = number")
    for pname, value in parameters.items():
        key = f"parameters.{_quote(pname)}"
        if pname not in PARAMETERS:
            close = difflib.get_close_matches(pname, PARAMETERS, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            r.fail(key, f"is not a parameter of the model ({hint}the names: truck-crane params)")
        r.number(key, value)

    commands = data.get("commands", {})
    if not isinstance(commands, dict):
        r.fail("commands", "must be a table of input = number or profile table")
    profiles = {}
    for cname, spec in commands.items():
        key = f"commands.{_quote(cname)}"
        if cname not in INPUT_INDEX:
            r.fail(key, f"is not an input of the model (inputs: {', '.join(INPUT_INDEX)})")
        profiles[cname] = r.profile(key, spec)
    return Scenario(name, dict(parameters), profiles, duration=float(duration),
                    output_interval=float(h), description=description)


def load_scenario(path) -> Scenario:
    """Read a scenario TOML file.

    Raises
    ------
    ScenarioFileError
        For a missing file, TOML syntax errors and any malformed key.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ScenarioFileError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ScenarioFileError(f"{path}: not a UTF-8 text file (TOML is UTF-8; {exc.reason} "
                                f"at byte {exc.start})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioFileError(f"{path}: not valid TOML ({exc})") from None
    if not data:
        raise ScenarioFileError(f"{path}: empty scenario (no keys; see scenarios/*.toml for the format)")
    return parse_scenario(data, str(path))


# ------------------------------------------------------------------------ writing
def _num(x) -> str:
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    return repr(float(x))


def _pulse_of(p: Profile):
    """(start, stop, value, ramp) if ``p`` is exactly ``Profile.pulse(...)``, else None."""
    if len(p.times) != 5 or p.values[0] != 0 or p.values[1] != 0 or p.values[4] != 0:
        return None
    start, stop, value = p.times[1], p.times[3], p.values[2]
    exact = p.times[2] - p.times[1]
    for ramp in [round(exact, d) for d in range(1, 16)] + [exact]:      # the shortest that reproduces p
        if ramp > 0 and Profile.pulse(start, stop, value, ramp) == p:
            return start, stop, value, ramp
    return None


def scenario_to_toml(s: Scenario) -> str:
    """TOML text of ``s`` that :func:`parse_scenario` reads back to an equal Scenario."""
    lines = [f"# Scenario {s.name}: truck-crane run SCENARIO.toml (format: crane_cosim.scenario_files)",
             f"name = {_toml_str(s.name)}", f"description = {_toml_str(s.description)}",
             f"duration = {_num(s.duration)}          # s",
             f"output_interval = {_num(s.output_interval)}   # s", "", "[parameters]"]
    unit = {n: p.unit for n, p in PARAMETERS.items()}
    for name, value in s.parameters.items():
        lines.append(f'"{name}" = {_num(value)}' + (f"   # {unit[name]}" if unit.get(name, "1") != "1" else ""))
    constants = {k: p for k, p in s.commands.items() if not callable(p)}
    if constants:
        lines += ["", "[commands]"] + [f'"{k}" = {_num(v)}' for k, v in constants.items()]
    for name, p in s.commands.items():
        if name in constants:
            continue
        lines += ["", f'[commands."{name}"]']
        pulse = _pulse_of(p)
        if pulse:
            start, stop, value, ramp = map(_num, pulse)
            lines.append(f"pulse = {{ start = {start}, stop = {stop}, value = {value}, ramp = {ramp} }}")
        else:
            lines.append(f"times = [{', '.join(map(_num, p.times))}]")
            lines.append(f"values = [{', '.join(map(_num, p.values))}]")
    return "\n".join(lines) + "\n"


def _toml_str(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def write_scenario(s: Scenario, path) -> Path:
    path = Path(path)
    path.write_text(scenario_to_toml(s))
    return path
