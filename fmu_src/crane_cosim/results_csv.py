"""Result CSV files: one header line of variable names, one row per output time.

Rows are written as they are computed, each flushed as a whole line, so an
interrupted run leaves a valid, truncated file; a write that fails (disk full, file
size limit) is cut back to the last whole row and raised as :class:`CsvWriteError`.
Numbers are written with 17 significant digits: reading a
file back gives the computed values exactly.  Booleans are 0/1.

Units: next to ``NAME.csv`` the writer puts ``NAME.units.json``, a JSON object
``{"columns": {column: {"unit": ..., "description": ...}}}`` with the SI unit of every
column (``"1"`` for ratios and flags), so that the CSV itself stays a plain table any
tool reads.

:func:`read_csv` reads our CSVs, fmpy's (``fmpy.util.write_csv``, ``fmpy simulate
--output-file``: quoted names, ``True``/``False``) and the SSP runner's (``Component.
variable`` names: the component whose columns are crane outputs is taken, its prefix
dropped).
"""
from __future__ import annotations

import csv
import json
import os
import signal
from pathlib import Path

import numpy as np

__all__ = ["CsvWriter", "CsvWriteError", "read_csv", "units_path", "write_units", "read_units", "output_units"]


def units_path(csv_path) -> Path:
    """``NAME.units.json`` beside ``NAME.csv``."""
    p = Path(csv_path)
    return p.with_name(p.stem + ".units.json")


def write_units(csv_path, columns: dict) -> Path:
    """Write the sidecar of ``csv_path``: ``columns`` maps name -> (unit, description)."""
    data = {"csv": Path(csv_path).name,
            "columns": {n: {"unit": u, "description": d} for n, (u, d) in columns.items()}}
    path = units_path(csv_path)
    path.write_text(json.dumps(data, indent=1) + "\n")
    return path


def read_units(csv_path) -> dict:
    """name -> unit from the sidecar of ``csv_path`` (empty if there is none)."""
    path = units_path(csv_path)
    if not path.is_file():
        return {}
    return {n: c["unit"] for n, c in json.loads(path.read_text())["columns"].items()}


def output_units() -> dict:
    """(unit, description) of ``time`` and every crane output."""
    from truck_crane.signals import OUTPUTS
    return {"time": ("s", "Simulation time"), **{s.name: (s.unit, s.description) for s in OUTPUTS}}

# A file-size limit (ulimit -f) kills the process with SIGXFSZ by default; ignored, the
# write fails with EFBIG instead and is reported like a full disk.
if hasattr(signal, "SIGXFSZ"):
    try:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    except ValueError:          # not the main thread: keep the default
        pass


def cut_back(file, good: int) -> None:
    """Close ``file`` after a failed write and truncate it to ``good`` bytes (drops the
    partly written line a failed flush leaves behind)."""
    try:
        fd = os.dup(file.fileno())
    except (OSError, ValueError):
        fd = None
    try:
        file.close()                  # its buffer may fail again: ignored
    except OSError:
        pass
    if fd is not None:
        try:
            os.ftruncate(fd, good)
        finally:
            os.close(fd)


class CsvWriteError(OSError):
    """Writing a result file failed; the file holds every whole row written before."""


class CsvWriter:
    """Incremental CSV writer (context manager).

    Parameters
    ----------
    path : path-like
    names : sequence of str
        Column names, ``time`` first.
    """

    def __init__(self, path, names, units: dict | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.names = list(names)
        if units is not None:      # name -> (unit, description); columns without one: ""
            write_units(self.path, {n: units.get(n, ("", "")) for n in self.names})
        self.rows = 0
        self._file = open(self.path, "w", newline="")
        self._good = 0              # bytes of whole lines known to be on disk
        self._put(",".join(self.names) + "\n", "the header")

    def _put(self, line: str, what: str) -> None:
        try:
            self._file.write(line)
            self._file.flush()
        except OSError as exc:
            self._cut_back()
            raise CsvWriteError(exc.errno, f"writing {self.path} failed at {what} "
                                f"({exc.strerror or exc}); it keeps the {self.rows} whole rows before") from None
        self._good += len(line.encode())

    def _cut_back(self) -> None:
        cut_back(self._file, self._good)

    def write(self, row) -> None:
        """Append one row (a sequence of numbers in column order), flushed whole."""
        line = ",".join(f"{float(x):.17g}" for x in row) + "\n"
        self._put(line, f"row {self.rows + 1}")
        self.rows += 1

    def write_array(self, result: np.ndarray) -> None:
        for row in np.column_stack([result[n].astype(float) for n in self.names]):
            self.write(row)

    def close(self) -> None:
        if not self._file.closed:
            try:
                self._file.close()
            except OSError:
                self._cut_back()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _number(text: str) -> float:
    t = text.strip()
    if t in ("True", "true"):
        return 1.0
    if t in ("False", "false"):
        return 0.0
    return float(t) if t else float("nan")


def _crane_names(names: list[str]) -> list[str]:
    """Column names with the crane component's prefix dropped (SSP runner CSVs)."""
    from truck_crane.signals import OUTPUT_INDEX
    if sum(n in OUTPUT_INDEX for n in names) > 0:
        return names
    counts = {}
    for n in names:
        prefix, _, rest = n.partition(".")
        if rest in OUTPUT_INDEX:
            counts[prefix] = counts.get(prefix, 0) + 1
    if not counts:
        return names
    crane = max(counts, key=counts.get)
    return [n[len(crane) + 1:] if n.startswith(crane + ".") and n[len(crane) + 1:] in OUTPUT_INDEX else n
            for n in names]


def read_csv(path, crane_names: bool = False) -> np.ndarray:
    """A result CSV as a structured array (float fields named by the header).

    ``crane_names`` renames ``Component.output`` columns of an SSP runner CSV to the
    crane's output names (the component with the most of them).
    """
    with open(path, newline="") as f:
        reader = csv.reader(f)
        names = [n.strip() for n in next(reader)]
        rows = [tuple(map(_number, r)) for r in reader if r]
    if crane_names:
        names = _crane_names(names)
    if len(set(names)) != len(names):
        raise ValueError("repeated column names")
    bad = [i for i, r in enumerate(rows) if len(r) != len(names)]
    if bad:
        raise ValueError(f"row {bad[0] + 2} has {len(rows[bad[0]])} values for {len(names)} columns")
    return np.array(rows, dtype=[(n, float) for n in names])
