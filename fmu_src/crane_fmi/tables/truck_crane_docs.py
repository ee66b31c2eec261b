"""Generated part of ``docs/fmu.md``: the TruckCrane variable lists.

``docs/fmu.md`` is hand-written except between the two marker lines below;
``python -m crane_fmi.tables.truck_crane_docs [docs/fmu.md]`` rewrites that
part from :mod:`crane_fmi.tables.truck_crane` (which is built from
``truck_crane.signals`` and ``truck_crane.parameters``), and a test checks that
the committed file is current.
"""
from __future__ import annotations

import sys
from pathlib import Path

from .truck_crane import DEFAULT_EXPERIMENT, TABLE, parameter_markdown, signal_markdown

BEGIN = "<!-- BEGIN GENERATED: python -m crane_fmi.tables.truck_crane_docs -->"
END = "<!-- END GENERATED -->"
DEFAULT_PATH = Path(__file__).resolve().parents[3] / "docs" / "fmu.md"


def generated_section() -> str:
    """Markdown of the inputs, outputs and parameters (between the markers, exclusive)."""
    counts = {c: len(TABLE.names(c)) for c in ("input", "output", "parameter")}
    start, stop, step = DEFAULT_EXPERIMENT
    return "\n".join([
        f"{counts['input']} inputs, {counts['output']} outputs, {counts['parameter']} parameters; "
        f"DefaultExperiment start {start:g} s, stop {stop:g} s, step {step:g} s. "
        "The value reference of a variable is its position in this list (inputs, outputs, "
        "parameters). All outputs are states: none depends directly on an input.",
        "", "### Inputs", "", signal_markdown("input"),
        "", "### Outputs", "", signal_markdown("output"),
        "", "### Parameters", "",
        "Value references follow the outputs in this order. All are `fixed` (set before "
        "initialization). Integer parameters select modes.", "",
        parameter_markdown(),
    ])


def render(text: str) -> str:
    """``text`` with the part between the markers replaced by :func:`generated_section`."""
    head, sep, rest = text.partition(BEGIN)
    if not sep or END not in rest:
        raise ValueError(f"the markers {BEGIN!r} and {END!r} are missing")
    tail = rest.split(END, 1)[1]
    return f"{head}{BEGIN}\n{generated_section()}\n{END}{tail}"


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0]) if args else DEFAULT_PATH
    path.write_text(render(path.read_text()))
    print(f"updated {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
