"""Validation report of the truck-crane model (issue 7).

``python -m crane_report [--short] [--out docs]`` runs the physics package
(:mod:`truck_crane`) and writes ``validation.md``, ``validation.json``,
``parameters.md`` and ``figures/*.png`` into the output folder. Every number in the
report is computed here from the current code; the only typed-in numbers are the
paper's values and the EN 13001-2 constants (:mod:`crane_report.references`).

A pure physics consumer: imports truck_crane, numpy, scipy and matplotlib, never an
FMI package.
"""
from .report import build

__all__ = ["build"]
