"""Result CSV files: one header line of variable names, one row per output time.

Rows are written as they are computed and flushed, so an interrupted run leaves a
valid, truncated file.  Numbers are written with 17 significant digits: reading a
file back gives the computed values exactly.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["CsvWriter", "read_csv"]


class CsvWriter:
    """Incremental CSV writer (context manager).

    Parameters
    ----------
    path : path-like
    names : sequence of str
        Column names, ``time`` first.
    """

    def __init__(self, path, names):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.names = list(names)
        self.rows = 0
        self._file = open(self.path, "w", newline="")
        self._file.write(",".join(self.names) + "\n")
        self._file.flush()

    def write(self, row) -> None:
        """Append one row (a sequence of numbers in column order)."""
        line = ",".join(f"{float(x):.17g}" for x in row) + "\n"
        self._file.write(line)          # one whole line at a time
        self.rows += 1
        if self.rows % 50 == 0:
            self._file.flush()

    def write_array(self, result: np.ndarray) -> None:
        for row in np.column_stack([result[n].astype(float) for n in self.names]):
            self.write(row)

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def read_csv(path) -> np.ndarray:
    """A result CSV as a structured array (float fields named by the header)."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        names = next(reader)
        rows = [tuple(map(float, r)) for r in reader if r]
    return np.array(rows, dtype=[(n, float) for n in names])
