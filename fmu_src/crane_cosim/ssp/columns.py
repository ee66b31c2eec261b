"""Result columns of a system and the NumPy type of its result.

Every engine records the same layout: a ``time`` column, then one column per
connector taking part in a connection (start and end, as ``Component.connector``,
in connection order), then the extra variables asked for.  The CSV file is
written by :class:`crane_cosim.results_csv.CsvWriter` (Reals in their shortest
exact form, Booleans as 0/1).
"""

import numpy as np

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


def result_dtype(columns):
    """NumPy dtype of the result: ``time`` and a field per ``(name, type_name)`` column."""
    return np.dtype([("time", np.float64)] + [(name, NUMPY_TYPES[type_name]) for name, type_name in columns])
