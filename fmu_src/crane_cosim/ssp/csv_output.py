"""Result columns, incremental CSV output and the NumPy result array.

Every engine writes the same layout: a ``time`` column, then one column per
connector taking part in a connection (start and end, as ``Component.connector``,
in connection order), then the extra variables asked for.  Reals are written
with 17 significant digits, Booleans as 0/1.  Each row is written with one
call on a line-buffered file, so an interrupted run leaves only complete rows.
"""

import numpy as np

from ..results_csv import cut_back   # also sets SIGXFSZ to ignored: a size limit is EFBIG

NUMPY_TYPES = {"Real": np.float64, "Integer": np.int64, "Enumeration": np.int64,
               "Boolean": np.bool_, "String": object}


def result_columns(plan, variables=None):
    """The ``(name, type_name)`` columns recorded for a system.

    Parameters
    ----------
    plan : SystemPlan
    variables : sequence of str, optional
        Extra ``'Component.variable'`` names.

    Returns
    -------
    list of tuple of (str, str)
    """
    from .errors import SSPError

    columns = {}
    for connection in plan.connections:
        columns.setdefault(connection.start_name, connection.type_name)
        columns.setdefault(connection.end_name, connection.type_name)
    for full_name in variables or ():
        component, _, variable = full_name.partition(".")
        if component not in plan.components or variable not in plan.components[component].variables:
            raise SSPError(f"variable {full_name!r} to record: no such component variable")
        columns.setdefault(full_name, plan.components[component].variables[variable].type)
    return list(columns.items())


def _header(name):
    return f'"{name}"' if "," in name or '"' in name else name


def _format(value, type_name):
    if type_name == "Real":
        return repr(float(value))
    if type_name == "Boolean":
        return "1" if value else "0"
    if type_name == "String":
        return '"' + str(value).replace('"', '""') + '"'
    return str(int(value))


class CsvResultWriter:
    """Collects result rows and writes them to a CSV file as they come.

    Parameters
    ----------
    columns : list of tuple of (str, str)
        As returned by :func:`result_columns`.
    path : path-like, optional
        CSV file; without it rows are only kept in memory.
    """

    def __init__(self, columns, path=None):
        self.columns = columns
        self.path = path
        self.rows = []
        self._file = None
        self._good = 0          # bytes of whole lines on disk
        if path is not None:
            self._file = open(path, "w", buffering=1, newline="")
            self._put(",".join(["time"] + [_header(name) for name, _ in columns]) + "\n")

    def _put(self, line):
        """Write one whole line; a failed write (disk full) is cut back to the last whole
        row (crane_cosim.results_csv does the same for the other result files)."""
        try:
            self._file.write(line)
            self._file.flush()
        except OSError:
            cut_back(self._file, self._good)
            self._file = None
            raise
        self._good += len(line.encode())

    def write(self, time, values):
        """Append one row: ``time`` and a ``{column: value}`` dict."""
        row = (time,) + tuple(values[name] for name, _ in self.columns)
        if self._file is not None:
            fields = [repr(float(time))] + [_format(value, type_name)
                                             for value, (_, type_name) in zip(row[1:], self.columns)]
            self._put(",".join(fields) + "\n")
        self.rows.append(row)

    def close(self):
        """Flush and close the file."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def to_array(self):
        """The rows as a NumPy structured array with a field per column."""
        dtype = [("time", np.float64)] + [(name, NUMPY_TYPES[type_name]) for name, type_name in self.columns]
        return np.array(self.rows, dtype=dtype)
