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
# REGISTRY of the FMUs to build: (FMU model name, slave script, bundled packages).
# Adding an FMU is one line; slave script stems must be unique.  The packages
# are copied to resources/ (crane_fmi carries the slave base class).
# ---------------------------------------------------------------------------
PKG = HERE / "fmu_src"
PARTS_PACKAGES = (PKG / "crane_fmi", PKG / "crane_parts")
FMUS = [
    ("LuffHydraulics", SLAVES / "luff_hydraulics_slave.py", PARTS_PACKAGES),
    ("CraneController", SLAVES / "crane_controller_slave.py", PARTS_PACKAGES),
    ("TruckCrane", SLAVES / "truck_crane_slave.py", (PKG / "crane_fmi", PKG / "truck_crane")),
]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", default=str(HERE / "dist"), help="output directory (default: dist/)")
    parser.add_argument("--only", nargs="*", help="build only these FMUs (model names)")
    args = parser.parse_args(argv)

    sys.path.insert(0, str(HERE / "fmu_src"))
    from crane_fmi.builder import build_fmu

    # ---- native crane kernel (truck_crane.native; owner: native backend) ----------
    # Compiled into fmu_src/truck_crane/_native/ so the TruckCrane FMU bundles it.
    from truck_crane.native import build_native
    try:
        print(f"native crane kernel: {build_native()}")
    except OSError as exc:          # no compiler: the FMU falls back to the Python kernels
        print(f"warning: native crane kernel not built ({exc})", file=sys.stderr)
    # ---------------------------------------------------------------------------------

    stems = [script.stem for _, script, _ in FMUS]
    if len(set(stems)) != len(stems):
        parser.error(f"slave module names must be unique, got {stems}")
    selected = [entry for entry in FMUS if not args.only or entry[0] in args.only]
    for name, script, packages in selected:
        path = build_fmu(script, args.dest, project_files=packages)
        if path.stem != name:
            print(f"error: {script} built {path.name}, expected {name}.fmu", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
