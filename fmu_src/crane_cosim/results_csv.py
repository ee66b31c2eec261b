"""Result CSV files: one header line of variable names, one row per output time.

One writer for every result file of the package (:class:`CsvWriter`: runs, sweeps,
charts, SSP runs):

- Rows are written as they are computed, each flushed as a whole line; a write that
  fails (disk full, file size limit) is cut back to the last whole row and raised as
  :class:`CsvWriteError`.
- Atomic (the plots too, through :func:`written_atomically`): the rows go to a
  temporary file beside the target, renamed onto it once
  the first row is on disk.  A run that ends before its first row (an error, a
  Ctrl-C while starting) leaves an earlier file of that name as it was; one that got
  further leaves a valid file of whole rows.  At that rename the files an earlier
  run left beside it (``replaces``: its plots, its animation) are removed, so a
  folder never mixes two runs; :meth:`CsvWriter.replaced_note` says which.
- Numbers: Reals with 17 significant digits by default (``number=repr`` for the
  shortest exact form); reading a file back gives the computed values exactly.
  Booleans are 0/1.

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

import contextlib
import csv
import json
import os
import signal
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["CsvWriter", "CsvWriteError", "read_csv", "units_path", "write_units", "read_units", "output_units",
           "replace_atomically", "temporary_beside", "written_atomically"]


def units_path(csv_path) -> Path:
    """``NAME.units.json`` beside ``NAME.csv``."""
    p = Path(csv_path)
    return p.with_name(p.stem + ".units.json")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_umask()


def temporary_beside(path, suffix=".partial"):
    """(fd, name) of a new temporary file beside ``path``, with the mode ``open`` would
    give ``path`` (mkstemp's are private)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.chmod(tmp, _MODE)
    return fd, tmp


def replace_atomically(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file beside it and a rename."""
    path = Path(path)
    fd, tmp = temporary_beside(path)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


@contextlib.contextmanager
def written_atomically(path):
    """Context manager giving a temporary path beside ``path`` (same suffix, so writers
    that go by it, such as matplotlib's ``savefig``, keep the format) that is renamed
    onto ``path`` when the block succeeds and removed when it fails."""
    path = Path(path)
    fd, tmp = temporary_beside(path, suffix=path.suffix)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _units_json(csv_path, columns: dict) -> bytes:
    data = {"csv": Path(csv_path).name,
            "columns": {n: {"unit": u, "description": d} for n, (u, d) in columns.items()}}
    return (json.dumps(data, indent=1) + "\n").encode()


def write_units(csv_path, columns: dict) -> Path:
    """Write the sidecar of ``csv_path``: ``columns`` maps name -> (unit, description)."""
    return replace_atomically(units_path(csv_path), _units_json(csv_path, columns))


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


def _g17(x: float) -> str:
    return f"{x:.17g}"


def _quoted(text: str) -> str:
    return '"' + text.replace('"', '""') + '"'


def _header(name: str) -> str:
    return _quoted(name) if "," in name or '"' in name else name


def _formatter(type_name: str, number):
    if type_name == "Boolean":
        return lambda v: "1" if v else "0"
    if type_name in ("Integer", "Enumeration"):
        return lambda v: str(int(v))
    if type_name == "String":
        return lambda v: _quoted(str(v))
    return lambda v: number(float(v))


class CsvWriter:
    """Incremental, atomic CSV writer (context manager).

    Parameters
    ----------
    path : path-like
    names : sequence of str
        Column names, ``time`` first.
    units : dict, optional
        name -> (unit, description): written to the sidecar (columns without one: "").
    types : sequence of str, optional
        FMI type name of each column (``Real``, ``Integer``, ``Boolean``, ``String``);
        default all Real.
    number : callable, optional
        float -> text of a Real (default 17 significant digits).
    replaces : iterable of str
        Names of files beside ``path`` that an earlier run wrote (its plots): removed
        when this file replaces the earlier one.
    """

    def __init__(self, path, names, units: dict | None = None, types=None, number=None, replaces=()):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.names = list(names)
        self.rows = 0
        self.replaced = []          # names of the earlier run's files this one replaced
        self._units = None if units is None else {n: units.get(n, ("", "")) for n in self.names}
        self._replaces = [n for n in dict.fromkeys(replaces)
                          if n not in (self.path.name, units_path(self.path).name)]
        number = number or _g17
        self._formats = [_formatter(t, number) for t in (types or ["Real"] * len(self.names))]
        fd, self._tmp = temporary_beside(self.path)
        self._file = os.fdopen(fd, "w", newline="")
        self._committed = False
        self._good = 0              # bytes of whole lines known to be on disk
        try:
            self._put(",".join(_header(n) for n in self.names) + "\n", "the header")
        except BaseException:
            self.close()
            raise

    def _put(self, line: str, what: str) -> None:
        try:
            self._file.write(line)
            self._file.flush()
        except OSError as exc:
            cut_back(self._file, self._good)
            kept = (f"it keeps the {self.rows} whole rows before" if self._committed else
                    "no row written" + (", the earlier file kept" if self.path.exists() else ""))
            raise CsvWriteError(exc.errno, f"writing {self.path} failed at {what} "
                                f"({exc.strerror or exc}); {kept}") from None
        self._good += len(line.encode())

    def _commit(self) -> None:
        """The first row is on disk: put the sidecar and the file in place of an earlier run's."""
        folder = self.path.parent
        earlier = [n for n in (self.path.name, units_path(self.path).name) if (folder / n).exists()]
        if self._units is not None:
            write_units(self.path, self._units)
        for name in self._replaces:
            if (folder / name).is_file():
                (folder / name).unlink()
                earlier.append(name)
        os.replace(self._tmp, self.path)
        self._committed = True
        self.replaced = earlier

    def write(self, row) -> None:
        """Append one row (a sequence of values in column order), flushed whole."""
        line = ",".join(f(x) for f, x in zip(self._formats, row)) + "\n"
        self._put(line, f"row {self.rows + 1}")
        self.rows += 1
        if not self._committed:
            self._commit()

    def written(self) -> str:
        """What is on disk, for a message: rows and file, or that an earlier file was kept."""
        if self._committed:
            return f"{self.rows} rows written to {self.path}"
        return f"no row written, the earlier {self.path} kept" if self.path.exists() else "no row written"

    def replaced_note(self) -> str:
        """One line naming the earlier run's files this one replaced ("" if none)."""
        if not self.replaced:
            return ""
        pngs = [n for n in self.replaced if n.endswith(".png")]
        names = [n for n in self.replaced if not n.endswith(".png")]
        names += [f"{len(pngs)} plot{'s' if len(pngs) > 1 else ''}"] if pngs else []
        return f"replaced an earlier run's {', '.join(names)} in {self.path.parent}/"

    def close(self) -> None:
        if not self._file.closed:
            try:
                self._file.close()
            except OSError:
                cut_back(self._file, self._good)
        if not self._committed:          # no row: an earlier file stays as it was
            Path(self._tmp).unlink(missing_ok=True)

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
