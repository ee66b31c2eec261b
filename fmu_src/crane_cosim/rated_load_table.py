"""Generate the rated-load table of the CraneController's rated capacity limiter.

The controller cannot import the crane's Python at run time (its C flavour has no
Python; the pythonfmu flavour bundles only crane_parts), so it carries the rated-load
chart as data: ``crane_parts/rated_load_chart.py`` (Python) and the generated region of
``crane_standalone/crane_controller/crane_controller.c`` (C, rendered from the Python
module, so both flavours read the same numbers).

The numbers are the chart's (:mod:`crane_cosim.chart`): for every support mode, boom
length and luffing angle of the grid, the static tipping load
(:func:`truck_crane.stability.tipping_load`), its rule percentage (85 % on outriggers,
75 % on tyres) capped at the nominal capacity. Unlike the printed 360 deg chart, which
keeps only the least of the boom over the rear, the side and the front, the table keeps
the rating of every slew direction of its grid (0 to 180 deg; the carrier is
symmetric left to right), so that the limiter knows the slewing zones. Its least over
0, 90 and 180 deg and the radius stored with it are the chart's own row
(tests/test_rated_load_table.py checks that against :func:`crane_cosim.chart.chart_rows`).

Usage (build time; about 14 minutes on one core)::

    python -m crane_cosim.rated_load_table            # rewrite both files
    python -m crane_cosim.rated_load_table --check    # recompute all, compare, rewrite nothing
"""
from __future__ import annotations

import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from . import chart

FMU_SRC = Path(__file__).resolve().parents[1]
PYTHON_TABLE = FMU_SRC / "crane_parts" / "rated_load_chart.py"
C_SOURCE = FMU_SRC / "crane_standalone" / "crane_controller" / "crane_controller.c"
COMMAND = "python -m crane_cosim.rated_load_table"
C_BEGIN = f"/* BEGIN GENERATED rated-load table: {COMMAND} */"
C_END = "/* END GENERATED rated-load table */"

#: the grid: boom lengths [m] (the AD-16's 8-18 m), luffing angles [deg] (its 0-75 deg
#: end stops), slew directions [deg] (0 over the rear, 90 over the side, 180 over the front)
LENGTHS = tuple(8.0 + k for k in range(11))
ANGLES_DEG = tuple(5.0 * k for k in range(16))
SLEWS_DEG = tuple(15.0 * k for k in range(13))
MODES = (0, 1)
#: digits kept: 0.1 kg (the tipping bisection resolves 5 kg), 1 mm
RATED_DECIMALS, RADIUS_DECIMALS = 1, 3


def _base(mode: int, length: float, angle_deg: float) -> dict:
    # the parameters chart._case sets, in its order
    return {"support.mode": mode, "boom.length_start": length, "luff.angle_start": math.radians(angle_deg)}


def _rated(mode: int, tipping: float) -> float:
    # chart._case's rule: the percentage of the tipping load, capped at the capacity
    return min(chart.DEFAULT_PERCENT[mode] / 100.0 * tipping, chart.NOMINAL_CAPACITY)


def compute_row(job):
    """``(ratings per slew direction [kg], chart radius [m])`` of one (mode, length, angle).

    The radius is the chart's: the working radius with the 360 deg rated load hanging,
    the boom in the least stable of the chart's directions (0, 90, 180 deg).
    """
    mode, length, angle_deg = job
    from truck_crane import stability
    from truck_crane.statics import EquilibriumError

    base = _base(mode, length, angle_deg)
    tips = {s: stability.tipping_load(dict(base, **{"slew.angle_start": math.radians(s)})) for s in SLEWS_DEG}
    tipping, slew = min((tips[s], s) for s in chart.SLEWS_DEG)
    try:
        radius = stability.working_radius(dict(base, **{"slew.angle_start": math.radians(slew),
                                                        "load.mass": _rated(mode, tipping)}))
    except EquilibriumError:
        radius = math.nan
    return [_rated(mode, tips[s]) for s in SLEWS_DEG], radius


def jobs():
    return [(m, L, a) for m in MODES for L in LENGTHS for a in ANGLES_DEG]


def compute(workers: int = 1) -> dict:
    """The whole table: ``{"rated": [mode][length][angle][slew], "radius": [mode][length][angle]}``."""
    todo = jobs()
    if workers <= 1:
        rows = [compute_row(j) for j in todo]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            rows = list(pool.map(compute_row, todo))
    rated, radius = {}, {}
    for (m, L, a), (r, rad) in zip(todo, rows):
        rated[m, L, a] = [round(x, RATED_DECIMALS) for x in r]
        radius[m, L, a] = round(rad, RADIUS_DECIMALS)
    nest = lambda d: [[[d[m, L, a] for a in ANGLES_DEG] for L in LENGTHS] for m in MODES]  # noqa: E731
    return {"rated": nest(rated), "radius": nest(radius)}


def _defaults() -> dict:
    from truck_crane.parameters import PARAMETERS
    return {"hook_mass": float(PARAMETERS["load.hook_mass"].value),
            "gravity": float(PARAMETERS["environment.gravity"].value)}


def _rows(values, indent: str, per_line: int) -> list[str]:
    text = [repr(float(v)) for v in values]
    return [indent + ", ".join(text[i:i + per_line]) + "," for i in range(0, len(text), per_line)]


def render_python(table: dict) -> str:
    d = _defaults()
    lines = [
        '"""Rated-load chart of the AD-16 as data, for the rated capacity limiter of',
        ":mod:`crane_parts.crane_controller`.",
        "",
        f"Generated by ``{COMMAND}`` (crane_cosim/rated_load_table.py says how) from",
        "the chart's rule (crane_cosim.chart) and the crane's statics (truck_crane.stability);",
        "do not edit. tests/test_rated_load_table.py fails while it is stale.",
        "",
        "RATED[mode][length][angle][slew]: rated load [kg] (load mass; the hook block extra)",
        "with the boom in that slew direction; RADIUS[mode][length][angle]: the chart's working",
        "radius [m] (the 360 deg rated load hanging). Modes 0 outriggers, 1 tyres.",
        '"""',
        "",
        f"RULE = {chart.RULE_SOURCE!r}",
        f"PERCENT = {dict(chart.DEFAULT_PERCENT)!r}",
        f"NOMINAL_CAPACITY = {float(chart.NOMINAL_CAPACITY)!r}  # kg",
        f"HOOK_MASS = {d['hook_mass']!r}  # kg, load.hook_mass of the chart's crane",
        f"GRAVITY = {d['gravity']!r}  # m/s2",
        f"MODES = {tuple(MODES)!r}",
        f"LENGTHS = {tuple(float(x) for x in LENGTHS)!r}  # m",
        f"ANGLES = {tuple(math.radians(a) for a in ANGLES_DEG)!r}  # rad, {ANGLES_DEG[0]:g}..{ANGLES_DEG[-1]:g} deg",
        f"SLEWS = {tuple(math.radians(s) for s in SLEWS_DEG)!r}  # rad, {SLEWS_DEG[0]:g}..{SLEWS_DEG[-1]:g} deg",
        "",
        "RATED = (",
    ]
    for m, mode in enumerate(table["rated"]):
        lines.append(f"    (  # mode {MODES[m]}")
        for i, length in enumerate(mode):
            lines.append(f"        (  # boom {LENGTHS[i]:g} m")
            for k, row in enumerate(length):
                lines.append(f"            ({', '.join(repr(float(v)) for v in row)}),  # {ANGLES_DEG[k]:g} deg")
            lines.append("        ),")
        lines.append("    ),")
    lines += [")", "", "RADIUS = ("]
    for m, mode in enumerate(table["radius"]):
        lines.append(f"    (  # mode {MODES[m]}")
        for i, length in enumerate(mode):
            lines.append(f"        ({', '.join(repr(float(v)) for v in length)}),  # boom {LENGTHS[i]:g} m")
        lines.append("    ),")
    lines.append(")")
    return "\n".join(lines) + "\n"


def _c_double(x: float) -> str:
    if not math.isfinite(x):
        return "NAN" if math.isnan(x) else ("-HUGE_VAL" if x < 0 else "HUGE_VAL")
    text = repr(float(x))
    return text if any(c in text for c in ".e") else text + ".0"


def _c_array(name: str, dims: str, flat, per_line: int) -> list[str]:
    text = [_c_double(v) for v in flat]
    lines = [f"static const double {name}{dims} = {{"]
    lines += ["    " + ", ".join(text[i:i + per_line]) + "," for i in range(0, len(text), per_line)]
    lines[-1] = lines[-1].rstrip(",")
    return lines + ["};"]


def render_c(module) -> str:
    """The generated C region (markers included) from the Python table module's numbers."""
    rated = [v for mode in module.RATED for length in mode for row in length for v in row]
    radius = [v for mode in module.RADIUS for length in mode for v in length]
    nm, nl, na, ns = len(module.MODES), len(module.LENGTHS), len(module.ANGLES), len(module.SLEWS)
    lines = [C_BEGIN,
             "/* crane_parts/rated_load_chart.py: RATED [kg], RADIUS [m] flattened in index order */",
             f"#define CHART_MODES {nm}", f"#define CHART_LENGTHS {nl}", f"#define CHART_ANGLES {na}",
             f"#define CHART_SLEWS {ns}",
             f"#define CHART_HOOK_MASS {_c_double(module.HOOK_MASS)}",
             f"#define CHART_GRAVITY {_c_double(module.GRAVITY)}"]
    lines += _c_array("CHART_LENGTH", "[CHART_LENGTHS]", module.LENGTHS, 6)
    lines += _c_array("CHART_ANGLE", "[CHART_ANGLES]", module.ANGLES, 4)
    lines += _c_array("CHART_SLEW", "[CHART_SLEWS]", module.SLEWS, 4)
    lines += _c_array("CHART_RATED", "[CHART_MODES * CHART_LENGTHS * CHART_ANGLES * CHART_SLEWS]", rated, 13)
    lines += _c_array("CHART_RADIUS", "[CHART_MODES * CHART_LENGTHS * CHART_ANGLES]", radius, 8)
    lines.append(C_END)
    return "\n".join(lines)


def splice_c(source: str, region: str) -> str:
    head, sep, rest = source.partition(C_BEGIN)
    if not sep or C_END not in rest:
        raise ValueError(f"{C_SOURCE.name}: the generated-region markers are missing")
    return head + region + rest.split(C_END, 1)[1]


def load_python_table(text: str):
    """The module namespace of a rendered table (literals only: parsed, not imported)."""
    import ast
    namespace = {}
    for node in ast.parse(text).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            namespace[node.targets[0].id] = ast.literal_eval(node.value)
    return argparse.Namespace(**namespace)


def c_is_current() -> bool:
    """The C region is the rendering of the committed Python table."""
    module = load_python_table(PYTHON_TABLE.read_text())
    source = C_SOURCE.read_text()
    return splice_c(source, render_c(module)) == source


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="recompute and compare; write nothing")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--c-only", action="store_true",
                        help="only re-render the C region from the committed Python table")
    args = parser.parse_args(argv)
    if args.c_only:
        module = load_python_table(PYTHON_TABLE.read_text())
    else:
        text = render_python(compute(max(1, args.workers)))
        if args.check:
            same = text == PYTHON_TABLE.read_text()
            print(f"{PYTHON_TABLE}: {'current' if same else 'STALE'}; C region: "
                  f"{'current' if c_is_current() else 'STALE'}")
            return 0 if same and c_is_current() else 1
        PYTHON_TABLE.write_text(text)
        print(f"wrote {PYTHON_TABLE}")
        module = load_python_table(text)
    C_SOURCE.write_text(splice_c(C_SOURCE.read_text(), render_c(module)))
    print(f"wrote the generated region of {C_SOURCE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
