"""``truck-crane params [PATTERN]``: the FMUs' parameters (and variables) as a table.

Read from the one variable table per FMU (:mod:`crane_fmi.tables`), which the FMU's
model description, its registration and the docs are built from: for TruckCrane
that table takes every parameter from ``truck_crane/data/ad16.toml``. So what this
prints is what the FMU and a scenario file's ``[parameters]`` accept, on an installed
copy too (no docs needed). Error messages about parameter names point here.
"""
from __future__ import annotations

import difflib
import fnmatch
import importlib
import os
import sys

__all__ = ["TABLE_MODULES", "KINDS", "ParamsError", "add_arguments", "matching", "format_rows", "main_params"]

#: FMU model name -> module holding its variable table (``TABLE``)
TABLE_MODULES = {"TruckCrane": "crane_fmi.tables.truck_crane",
                 "LuffHydraulics": "crane_fmi.tables.luff_hydraulics",
                 "CraneController": "crane_fmi.tables.crane_controller"}
KINDS = ("parameter", "input", "output")


class ParamsError(ValueError):
    """A pattern that matches nothing: one line, exit status 2."""


def add_arguments(p) -> None:
    p.add_argument("pattern", nargs="?", metavar="PATTERN",
                   help="part of a name (case-insensitive), or a glob such as 'boom.EI*'; default: all")
    p.add_argument("--fmu", choices=tuple(TABLE_MODULES), default="TruckCrane",
                   help="whose variables (default: TruckCrane, the one scenario files set)")
    p.add_argument("--kind", choices=(*KINDS, "all"), default="parameter",
                   help="parameter (default; a scenario's [parameters]), input (a scenario's [commands]), "
                        "output (result columns) or all")


def _matches(name: str, pattern: str | None) -> bool:
    if not pattern:
        return True
    if any(c in pattern for c in "*?["):
        return fnmatch.fnmatchcase(name.lower(), pattern.lower())
    return pattern.lower() in name.lower()


def matching(table, pattern=None, kinds=("parameter",)) -> list:
    """The table's variables of causality ``kinds`` whose name matches ``pattern``."""
    return [v for v in table if v.causality in kinds and _matches(v.name, pattern)]


def _number(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _range(v) -> str:
    if v.min is None and v.max is None:
        return ""
    return f"[{'' if v.min is None else _number(v.min)}, {'' if v.max is None else _number(v.max)}]"


def format_rows(variables, with_kind=False) -> list[str]:
    """Aligned lines: name, (causality,) value (start), unit, range, description."""
    head = ["name", *(["kind"] if with_kind else []), "value", "unit", "range", "description"]
    rows = [[v.name, *([v.causality] if with_kind else []), _number(v.start),
             "" if v.unit in (None, "1") else v.unit, _range(v), v.description] for v in variables]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head) - 1)]
    return ["  ".join(c.ljust(w) for c, w in zip(r[:-1], widths)) + "  " + r[-1] for r in [head, *rows]]


def main_params(args) -> int:
    table = importlib.import_module(TABLE_MODULES[args.fmu]).TABLE
    kinds = KINDS if args.kind == "all" else (args.kind,)
    found = matching(table, args.pattern, kinds)
    if not found:
        names = [v.name for v in table if v.causality in kinds]
        close = difflib.get_close_matches(args.pattern, names, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        what = "variable" if args.kind == "all" else args.kind
        raise ParamsError(f"params {args.pattern!r}: no {args.fmu} {what} matches "
                          f"({len(names)} {what}s; --kind all searches inputs and outputs too){hint}")
    try:
        sys.stdout.write("\n".join(format_rows(found, with_kind=args.kind == "all")) + "\n")
        sys.stdout.flush()
    except BrokenPipeError:          # `truck-crane params | head`: the reader has enough
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0
