"""The AD-16 parameter table and its validation.

The table lives in ``data/ad16.toml``; this module is the only reader. Names are the
FMU's structured parameter names (``boom.EI_vertical``), values SI.

Parsing the TOML (pure-Python ``tomllib``) costs a fresh process about 5 ms, much of an
FMU's instantiation; so the parsed table is kept beside it as JSON (``ad16.toml.json``,
written where the folder is writable, e.g. when an FMU is built, and bundled with it),
tagged with the CRC-32 of the TOML it came from: a cache that does not match the TOML,
or does not parse, is ignored and the TOML read. JSON is parsed, never evaluated.
"""
from __future__ import annotations

import json
import math
import os
import zlib
from typing import Mapping, NamedTuple

__all__ = ["Parameter", "PARAMETERS", "ParameterError", "default_parameters",
           "resolve_parameters", "total_mass"]


class Parameter(NamedTuple):
    """One physical or numerical parameter of the crane model (immutable; a NamedTuple,
    not a dataclass: importing dataclasses and building the class cost a fresh FMU
    process about 3 ms of its start-up)."""

    name: str
    value: float
    unit: str
    min: float
    max: float
    description: str
    basis: str
    type: str = "Real"          # "Real" or "Integer"


class ParameterError(ValueError):
    """A parameter value outside its allowed range (or unknown)."""

    def __init__(self, name: str, value, lo=None, hi=None, reason: str | None = None):
        self.name, self.value, self.lo, self.hi = name, value, lo, hi
        if reason is None:
            reason = f"outside the allowed range [{lo:g}, {hi:g}]"
        super().__init__(f"parameter {name} = {value!r} is {reason}")


DATA_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
TABLE_FILE = "ad16.toml"
CACHE_FILE = TABLE_FILE + ".json"       # not in git: written from the TOML


def _read_cache(directory: str, crc: int):
    """The groups of the cached parse if it was made from a TOML with this CRC, else None."""
    try:
        with open(os.path.join(directory, CACHE_FILE), "rb") as f:
            cache = json.loads(f.read())
    except (OSError, ValueError):
        return None
    if not (isinstance(cache, dict) and cache.get("toml_crc32") == crc
            and isinstance(cache.get("groups"), dict)):
        return None
    return cache["groups"]


def _write_cache(directory: str, crc: int, groups: dict) -> None:
    """Write the cache atomically; silently not where the folder is read-only."""
    target = os.path.join(directory, CACHE_FILE)
    tmp = f"{target}.{os.getpid()}.tmp"
    try:
        with open(tmp, "w") as f:
            json.dump({"toml_crc32": crc, "groups": groups}, f)
        os.replace(tmp, target)
    except OSError:
        try:
            os.unlink(tmp)
        except OSError:
            pass


def parse_table(directory: str = DATA_DIR) -> dict:
    """``{group: {key: entry}}`` of ``directory``/ad16.toml, from the cache where it matches."""
    with open(os.path.join(directory, TABLE_FILE), "rb") as f:
        text = f.read()
    crc = zlib.crc32(text)
    groups = _read_cache(directory, crc)
    if groups is None:
        import tomllib       # only without a matching cache: about 5 ms with the parse
        groups = tomllib.loads(text.decode("utf-8"))
        _write_cache(directory, crc, groups)
    return groups


class ParameterTableError(ValueError):
    """ad16.toml is missing, not TOML or lacks an entry's field: one line naming the file
    (and, for TOML, the line and column)."""


def _load_table() -> dict[str, Parameter]:
    table = {}
    try:
        for group, entries in parse_table().items():
            for key, e in entries.items():
                name = f"{group}.{key}"
                table[name] = Parameter(name=name, value=e["value"], unit=e["unit"],
                                        min=e["min"], max=e["max"],
                                        description=e["description"], basis=e["basis"],
                                        type=e.get("type", "Real"))
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:   # TOMLDecodeError: a ValueError
        why = (f"not valid TOML ({exc})" if type(exc).__name__ == "TOMLDecodeError"
               else f"{type(exc).__name__}: {exc}")
        raise ParameterTableError(f"the parameter table {os.path.join(DATA_DIR, TABLE_FILE)} cannot be read: "
                                  f"{why}") from None
    return table


PARAMETERS: dict[str, Parameter] = _load_table()
# load.ground_level that takes the load-ground contact out: the lowest allowed level,
# far below any hanging load
NO_GROUND: float = PARAMETERS["load.ground_level"].min


def default_parameters() -> dict[str, float]:
    """Return a fresh ``{name: value}`` dict of the AD-16 set."""
    return {n: p.value for n, p in PARAMETERS.items()}


def resolve_parameters(overrides: Mapping[str, float] | None = None) -> dict[str, float]:
    """Defaults updated by ``overrides``, validated against names, types and ranges.

    Raises
    ------
    ParameterError
        For an unknown name, a non-finite value, a value outside ``[min, max]`` or an
        inconsistent combination (e.g. a start length beyond the boom's limits).
    """
    values = default_parameters()
    for name, value in (overrides or {}).items():
        if name not in PARAMETERS:
            raise ParameterError(name, value, reason="not a parameter of the model")
        values[name] = value
    for name, value in values.items():
        p = PARAMETERS[name]
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(name, value, reason="not a number") from None
        if not math.isfinite(v):
            raise ParameterError(name, value, p.min, p.max)
        if p.type == "Integer":
            if v != round(v):
                raise ParameterError(name, value, reason="not an integer")
            v = int(round(v))
        if not (p.min <= v <= p.max):
            raise ParameterError(name, value, p.min, p.max)
        values[name] = v
    _check_consistency(values)
    return values


def _check_range(values, name, lo, hi):
    v = values[name]
    if not (lo <= v <= hi):
        raise ParameterError(name, v, lo, hi)


def _check_consistency(v: dict) -> None:
    """Ranges that depend on other parameters."""
    _check_range(v, "boom.length_max", v["boom.length_min"], v["boom.length_min"] + 2 * v["boom.section_length"])
    _check_range(v, "boom.length_start", v["boom.length_min"], v["boom.length_max"])
    _check_range(v, "luff.angle_start", v["boom.angle_min"], v["boom.angle_max"])
    _check_range(v, "boom.section_length", 0.5, v["boom.length_min"] - 0.3)
    _check_range(v, "hoist.rope_length_start", 0.5, 100.0)
    if v["support.mode"] == 1 and v["travel.mode"] not in (0, 1):
        raise ParameterError("travel.mode", v["travel.mode"], 0, 1)
    if v["hoist.mode"] == 0 and v["load.lift_case"] not in (1, 4):
        raise ParameterError("load.lift_case", v["load.lift_case"], 1, 4,
                             reason="not 1 (hanging) or 4 (impact load) with hoist.mode = 0 "
                                    "(rigid rope); cases 2 and 3 start the load on the ground with "
                                    "a set part or none of its weight in the rope, which the rigid "
                                    "rope's start (taut, its force the constraint's) cannot give "
                                    "(hoist.mode 1 or 2)")
    if v["load.lift_case"] == 2:
        w = (v["load.mass"] + v["load.hook_mass"]) * v["environment.gravity"]   # hook weight
        _check_range(v, "load.initial_rope_force", 0.0, w)


def total_mass(v: Mapping[str, float]) -> float:
    """Mass of crane, hook and load [kg] (the weight the supports carry / g)."""
    names = ["outrigger.mass"] * 4 + [
        "chassis.front_beam_mass", "chassis.rear_beam_mass", "chassis.long_beam_mass",
        "chassis.cab_mass", "chassis.drive_mass", "upper.cab_mass", "upper.drive_mass",
        "upper.stand_mass", "counterweight.mass", "boom.base_mass", "boom.middle_mass",
        "boom.fly_mass", "boom.head_mass", "load.mass", "load.hook_mass"]
    return float(sum(v[n] for n in names))
