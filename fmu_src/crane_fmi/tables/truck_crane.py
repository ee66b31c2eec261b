"""Variable table of the TruckCrane FMU, built from the physics package's own lists.

Nothing here is typed by hand: the inputs are :data:`truck_crane.signals.INPUTS`,
the outputs :data:`truck_crane.signals.OUTPUTS` and the parameters every entry of
:data:`truck_crane.parameters.PARAMETERS` (names, units, ranges, descriptions and
start values).  The table is laid out in three contiguous blocks -- inputs,
outputs, parameters, each in the order of its source -- so the value reference
of a variable is its position in that order, and the slave moves the whole
input and output vectors with one indexed copy each.

The crane's outputs are states of its integrator (positions, rates, forces
computed from the state at the end of the step): none depends directly on an
input, so every output declares ``dependencies=""``.
"""
from __future__ import annotations

import numpy as np

from truck_crane.parameters import PARAMETERS
from truck_crane.signals import INPUTS, OUTPUTS

from ..variables import (VariableTable, boolean_output, integer_parameter, real_input,
                         real_output, real_parameter)

#: (start, stop, step) of the model description's DefaultExperiment.
DEFAULT_EXPERIMENT = (0.0, 20.0, 0.01)


def _sentence(text: str) -> str:
    text = text.strip()
    return text if text.endswith(".") else text + "."


def _cell(text) -> str:
    """Text safe inside a Markdown table cell."""
    return str(text).replace("|", "\\|").replace("\n", " ").strip()


def _input(signal):
    return real_input(signal.name, signal.unit, _sentence(signal.description), 0.0)


def _output(signal):
    if signal.type == "Boolean":
        return boolean_output(signal.name, _sentence(signal.description), depends_on=())
    return real_output(signal.name, signal.unit, _sentence(signal.description), depends_on=())


def _parameter(p):
    if p.type == "Integer":
        return integer_parameter(p.name, _sentence(p.description), int(p.value), min=p.min, max=p.max)
    return real_parameter(p.name, p.unit, _sentence(p.description), p.value, min=p.min, max=p.max)


TABLE = VariableTable([*map(_input, INPUTS), *map(_output, OUTPUTS),
                       *map(_parameter, PARAMETERS.values())])

#: Value references of the inputs, in :data:`truck_crane.signals.INPUTS` order.
INPUT_VRS = np.array([TABLE.value_reference(s.name) for s in INPUTS], dtype=np.intp)
#: Value references of the outputs, in :data:`truck_crane.signals.OUTPUTS` order.
OUTPUT_VRS = np.array([TABLE.value_reference(s.name) for s in OUTPUTS], dtype=np.intp)
#: Value references of the parameters, in :data:`truck_crane.parameters.PARAMETERS` order.
PARAMETER_VRS = np.array([TABLE.value_reference(n) for n in PARAMETERS], dtype=np.intp)
#: The input and output blocks as slices of the value array (views, no copies).
INPUT_BLOCK = slice(int(INPUT_VRS[0]), int(INPUT_VRS[-1]) + 1)
OUTPUT_BLOCK = slice(int(OUTPUT_VRS[0]), int(OUTPUT_VRS[-1]) + 1)
assert np.array_equal(np.arange(len(TABLE))[INPUT_BLOCK], INPUT_VRS)
assert np.array_equal(np.arange(len(TABLE))[OUTPUT_BLOCK], OUTPUT_VRS)


def parameter_markdown() -> str:
    """The parameters as a Markdown table with unit, default, range and basis (for the docs)."""
    lines = ["| name | type | unit | default | min | max | description | basis |",
             "|---|---|---|---|---|---|---|---|"]
    for p in PARAMETERS.values():
        unit = "" if p.type == "Integer" else p.unit
        lines.append(f"| `{p.name}` | {p.type} | {unit} | {p.value:g} | {p.min:g} | {p.max:g} "
                     f"| {_cell(_sentence(p.description))} | {_cell(p.basis)} |")
    return "\n".join(lines)


def signal_markdown(causality: str) -> str:
    """The inputs or outputs as a Markdown table (value reference, type, unit, description)."""
    signals = INPUTS if causality == "input" else OUTPUTS
    lines = ["| value ref. | name | type | unit | description |", "|---|---|---|---|---|"]
    for s in signals:
        unit = "" if s.type == "Boolean" else s.unit
        lines.append(f"| {TABLE.value_reference(s.name)} | `{s.name}` | {s.type} | {unit} "
                     f"| {_cell(_sentence(s.description))} |")
    return "\n".join(lines)
