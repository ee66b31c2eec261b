"""Build all FMUs of the project into ``dist/`` (or ``--dest``).

Usage::

    python build_fmu.py [--dest DIR] [--only NAME ...]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SLAVES = HERE / "fmu_src" / "crane_fmi" / "slaves"

# ---------------------------------------------------------------------------
# REGISTRY of the FMUs to build: (FMU model name, slave script).
# Adding an FMU is one line; slave script stems must be unique.
# ---------------------------------------------------------------------------
FMUS = [
    ("LuffHydraulics", SLAVES / "luff_hydraulics_slave.py"),
    ("CraneController", SLAVES / "crane_controller_slave.py"),
    # ("TruckCrane", SLAVES / "truck_crane_slave.py"),  # added by the physics engineer
]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", default=str(HERE / "dist"), help="output directory (default: dist/)")
    parser.add_argument("--only", nargs="*", help="build only these FMUs (model names)")
    args = parser.parse_args(argv)

    sys.path.insert(0, str(HERE / "fmu_src"))
    from crane_fmi.builder import build_fmu

    stems = [script.stem for _, script in FMUS]
    if len(set(stems)) != len(stems):
        parser.error(f"slave module names must be unique, got {stems}")
    selected = [(n, s) for n, s in FMUS if not args.only or n in args.only]
    for name, script in selected:
        path = build_fmu(script, args.dest)
        if path.stem != name:
            print(f"error: {script} built {path.name}, expected {name}.fmu", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
