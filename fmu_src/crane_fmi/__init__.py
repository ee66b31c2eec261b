"""FMI glue shared by the project's pythonfmu slaves.

* :mod:`crane_fmi.units` -- SI unit definitions,
* :mod:`crane_fmi.variables` -- the per-FMU variable table,
* :mod:`crane_fmi.slave_base` -- :class:`TableSlave`, the array-backed slave mixin,
* :mod:`crane_fmi.model_description` -- lxml post-processing of modelDescription.xml,
* :mod:`crane_fmi.builder` -- :func:`build_fmu`.

The slave scripts of the FMUs live in :mod:`crane_fmi.slaves`.
"""
from .variables import (Variable, VariableTable, boolean_output, boolean_parameter,
                        integer_parameter, real_input, real_output, real_parameter)
from .units import SI_UNITS, UnitDefinition

__all__ = ["Variable", "VariableTable", "real_input", "real_output", "real_parameter",
           "boolean_parameter", "boolean_output", "integer_parameter", "SI_UNITS",
           "UnitDefinition", "TableSlave", "build_fmu", "complete_model_description"]


def __getattr__(name):  # lazy: importing the table does not import pythonfmu or lxml
    if name == "TableSlave":
        from .slave_base import TableSlave
        return TableSlave
    if name == "build_fmu":
        from .builder import build_fmu
        return build_fmu
    if name == "complete_model_description":
        from .model_description import complete_model_description
        return complete_model_description
    raise AttributeError(name)
