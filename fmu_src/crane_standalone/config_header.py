"""The per-FMU C header ``<identifier>_config.h``, written from the FMU's VariableTable.

The table is the one that feeds the pythonfmu flavour (:mod:`crane_fmi.tables`), so
value references, types, causality, variability, start values and ranges cannot
differ between the flavours. The header defines

* ``VR_<NAME>`` for every variable (``cylinder.bore_diameter`` -> ``VR_CYLINDER_BORE_DIAMETER``),
* ``FMU_MODEL_IDENTIFIER``, ``FMU_GUID``, ``FMU_STATE_IDENTITY`` (16 bytes of
  SHA-256(GUID), carried by serialized states), ``FMU_N_VARIABLES``,
* ``FMU_VARIABLE_TABLE``: the initializer of the ``FmuVariable`` array (fmu_model.h),
  with the bounds also as Python's ``str()`` writes them, for the same messages.

The layer's own constants go to ``fmu_layer_config.h`` (:func:`layer_header`).

``python -m crane_standalone.config_header LuffHydraulics`` prints it (with a
placeholder GUID) for reading while writing a model.
"""
from __future__ import annotations

import hashlib
import re
import sys

_TYPES = {"Real": "FMU_REAL", "Integer": "FMU_INTEGER", "Boolean": "FMU_BOOLEAN"}
_CAUSALITIES = {"parameter": "FMU_PARAMETER", "input": "FMU_INPUT", "output": "FMU_OUTPUT"}
_VARIABILITIES = {"fixed": "FMU_FIXED", "tunable": "FMU_TUNABLE", "discrete": "FMU_DISCRETE",
                  "continuous": "FMU_CONTINUOUS"}


def c_identifier(name: str) -> str:
    """``VR_`` macro of a variable name: upper case, anything else than letters and
    digits becomes ``_`` (``q[3]`` -> ``VR_Q_3_``)."""
    return "VR_" + re.sub(r"[^A-Za-z0-9]", "_", name).upper()


def state_identity(guid: str) -> bytes:
    """The 16 bytes a serialized state of the FMU with ``guid`` carries."""
    return hashlib.sha256(guid.encode()).digest()[:16]


def c_string(text: str) -> str:
    """A C string literal of ``text`` (ASCII letters, digits and a few signs as they
    are, every other byte an octal escape: no trigraphs, no surprises)."""
    out = []
    for b in text.encode():
        c = chr(b)
        out.append(c if c.isascii() and (c.isalnum() or c in " ._[]()-+,:;=/") else f"\\{b:03o}")
    return '"' + "".join(out) + '"'


def c_double(x: float) -> str:
    """A C literal of ``x`` that reads back exactly (Python's repr)."""
    x = float(x)
    if x != x:
        raise ValueError("NaN start values cannot be compiled in")
    if x in (float("inf"), float("-inf")):
        return "HUGE_VAL" if x > 0 else "(-HUGE_VAL)"
    text = repr(x)
    return text if ("." in text or "e" in text) else text + ".0"


def _bound(value, lower: bool) -> str:
    if value is None:
        return "(-HUGE_VAL)" if lower else "HUGE_VAL"
    return c_double(value)


#: the layer's own header (the same for every FMU), included by fmi2/fmu_layer.c only
LAYER_HEADER = "fmu_layer_config.h"


def layer_header() -> str:
    """``fmu_layer_config.h``: the Python slave's constants the layer shares with it,
    ``FMU_STEP_TIME_TOLERANCE`` (a step starts where the last one ended, within this
    times max(1, |t_last|): crane_fmi.slave_base.STEP_TIME_TOLERANCE)."""
    from crane_fmi.slave_base import STEP_TIME_TOLERANCE
    return "\n".join([
        "/* fmu_layer_config.h: written by crane_standalone.config_header from crane_fmi.slave_base; do not edit. */",
        "#ifndef CRANE_FMU_LAYER_CONFIG_H", "#define CRANE_FMU_LAYER_CONFIG_H", "",
        f"#define FMU_STEP_TIME_TOLERANCE {c_double(STEP_TIME_TOLERANCE)}", "", "#endif", ""])


def render(table, identifier: str, guid: str) -> str:
    """The header text for ``table`` (a VariableTable)."""
    macros = {}
    for vr, v in enumerate(table):
        macro = c_identifier(v.name)
        if macro in macros:
            raise ValueError(f"{v.name!r} and {macros[macro][0]!r} both map to {macro}")
        macros[macro] = (v.name, vr)
    guard = re.sub(r"[^A-Za-z0-9]", "_", identifier).upper() + "_CONFIG_H"
    identity = ", ".join(f"0x{b:02x}" for b in state_identity(guid))
    lines = [
        f"/* {identifier}_config.h: written by crane_standalone.config_header from the FMU's",
        " * crane_fmi.tables variable table (the one of the pythonfmu flavour); do not edit. */",
        f"#ifndef {guard}", f"#define {guard}", "", "#include <math.h>", "",
        f"#define FMU_MODEL_IDENTIFIER {c_string(identifier)}",
        f"#define FMU_GUID {c_string(guid)}",
        f"#define FMU_STATE_IDENTITY {{{identity}}}",
        f"#define FMU_N_VARIABLES {len(table)}", "", "/* value references */"]
    lines += [f"#define {macro} {vr}u /* {name} */" for macro, (name, vr) in macros.items()]
    lines += ["", "/* name, type, causality, variability, start, min, max, str(min), str(max) */",
              "#define FMU_VARIABLE_TABLE \\"]
    rows = []
    for v in table:
        start = float(v.start)
        rows.append(f"    {{{c_string(v.name)}, {_TYPES[v.type]}, {_CAUSALITIES[v.causality]}, "
                    f"{_VARIABILITIES[v.variability]}, {c_double(start)}, {_bound(v.min, True)}, "
                    f"{_bound(v.max, False)}, {c_string(str(v.min))}, {c_string(str(v.max))}}}")
    lines.append(", \\\n".join(rows))
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    from .specs import STANDALONE_FMUS
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or args[0] not in STANDALONE_FMUS:
        print(f"usage: python -m crane_standalone.config_header {{{','.join(STANDALONE_FMUS)}}}", file=sys.stderr)
        return 2
    spec = STANDALONE_FMUS[args[0]]
    sys.stdout.write(render(spec.variable_table(), spec.model_identifier, "(GUID of the build)"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
