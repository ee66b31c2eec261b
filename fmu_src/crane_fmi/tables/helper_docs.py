"""Generated part of ``docs/helper_fmus.md``: the LuffHydraulics and CraneController variables.

``python -m crane_fmi.tables.helper_docs [docs/helper_fmus.md]`` rewrites the parts
between the marker lines from the two variable tables; a test checks that the
committed file is current.
"""
from __future__ import annotations

import sys
from pathlib import Path

from . import crane_controller, luff_hydraulics

TABLES = {"LuffHydraulics": luff_hydraulics.TABLE, "CraneController": crane_controller.TABLE}
DEFAULT_PATH = Path(__file__).resolve().parents[3] / "docs" / "helper_fmus.md"


def markers(name: str) -> tuple[str, str]:
    return (f"<!-- BEGIN GENERATED {name}: python -m crane_fmi.tables.helper_docs -->",
            f"<!-- END GENERATED {name} -->")


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ").strip()


def table_markdown(table) -> str:
    """Inputs, outputs and parameters of ``table`` as one Markdown table, in value-reference order."""
    lines = ["| name | causality | type | unit | start | range | description |",
             "|---|---|---|---|---|---|---|"]
    for v in table:
        rng = "" if v.min is None and v.max is None else f"{'' if v.min is None else f'{v.min:g}'} .. " \
                                                         f"{'' if v.max is None else f'{v.max:g}'}"
        start = f"{v.start:g}" if isinstance(v.start, float) else str(v.start).lower()
        lines.append(f"| `{v.name}` | {v.causality} | {v.type} | {v.unit or ''} | {start} | {rng} "
                     f"| {_cell(v.description)} |")
    return "\n".join(lines)


def render(text: str) -> str:
    for name, table in TABLES.items():
        begin, end = markers(name)
        head, sep, rest = text.partition(begin)
        if not sep or end not in rest:
            raise ValueError(f"the markers for {name} are missing")
        text = f"{head}{begin}\n{table_markdown(table)}\n{end}{rest.split(end, 1)[1]}"
    return text


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0]) if args else DEFAULT_PATH
    path.write_text(render(path.read_text()))
    print(f"updated {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
