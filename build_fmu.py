"""Build the project's FMUs and SSP packages into ``dist/`` (or ``--dest``).

Usage::

    python build_fmu.py [--dest DIR] [--only NAME ...] [-v]

The same as ``truck-crane build``; the code is :mod:`crane_cosim.build`.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "fmu_src"))

from crane_cosim.build import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())
