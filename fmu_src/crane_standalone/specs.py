"""Which FMUs have a standalone flavour: one :class:`StandaloneSpec` per FMU.

Adding a model is one entry in :data:`STANDALONE_FMUS` (its C sources implement
``fmi2/fmu_model.h`` and include ``<identifier>_config.h``). The SSP packages of
:mod:`crane_cosim.ssp_packages` are built from standalone FMUs as soon as every FMU a
package carries has an entry here (:func:`systems_available`).
"""
from __future__ import annotations

from pathlib import Path
from typing import NamedTuple, Optional, Tuple

from . import C_SOURCES


class StandaloneSpec(NamedTuple):
    """What the builder needs for one standalone FMU.

    Parameters
    ----------
    name : str
        modelName, the same as the pythonfmu flavour's (its slave class name).
    table : str
        ``module:attribute`` of its :class:`crane_fmi.variables.VariableTable` (imported
        when needed, so that listing the specs imports no model).
    sources : tuple of path
        The model's C files (the generic layer is added by the builder).
    include_dirs : tuple of path
        Folders whose ``*.h`` the sources include (copied flat into ``sources/``).
    description : str
        ``fmiModelDescription@description``: the slave class's first docstring line.
    default_experiment : tuple
        (start, stop, step) as the slave's ``default_experiment_values``.
    identifier : str, optional
        modelIdentifier (binary name); default ``name``.
    """

    name: str
    table: str
    sources: Tuple[Path, ...]
    include_dirs: Tuple[Path, ...]
    description: str
    default_experiment: Tuple[float, float, float]
    identifier: Optional[str] = None

    @property
    def model_identifier(self) -> str:
        return self.identifier or self.name

    def variable_table(self):
        import importlib
        module, _, attribute = self.table.partition(":")
        return getattr(importlib.import_module(module), attribute)


def _native_build():
    """truck_crane.native_build: the crane's C sources (kernel, C start, simulator)."""
    from truck_crane import native_build
    return native_build


#: The generic layer's C sources, in every standalone FMU.
LAYER_DIR = C_SOURCES / "fmi2"

STANDALONE_FMUS = {
    "LuffHydraulics": StandaloneSpec(
        "LuffHydraulics", "crane_fmi.tables.luff_hydraulics:TABLE",
        (C_SOURCES / "luff_hydraulics" / "luff_hydraulics.c",), (),
        "Luffing cylinder with proportional 4/3 valve, chamber pressure dynamics and load holding.",
        (0.0, 10.0, 1e-3)),
    "CraneController": StandaloneSpec(
        "CraneController", "crane_fmi.tables.crane_controller:TABLE",
        (C_SOURCES / "crane_controller" / "crane_controller.c",), (),
        "Operator command profiles, luff-angle PI, slew-speed control and load-moment limiter.",
        (0.0, 20.0, 1e-2)),
    "TruckCrane": StandaloneSpec(
        "TruckCrane", "crane_fmi.tables.truck_crane:TABLE",
        (C_SOURCES / "truck_crane" / "truck_crane.c", *_native_build().STANDALONE_SOURCES),
        (_native_build().PACKAGE_DIR / "native_src",),
        "18-coordinate truck-crane dynamics (Mijailovic), AD-16 parameters, drives, rope, supports.",
        (0.0, 20.0, 0.01)),
}


def systems_available(system_fmus: dict) -> list:
    """The systems (of ``{system: FMU model names it carries}``) whose every FMU has a
    standalone flavour."""
    return [s for s, names in system_fmus.items() if all(n in STANDALONE_FMUS for n in names)]
