"""Standalone FMI 2.0 co-simulation FMUs: the project's models in C, no Python inside.

* ``fmi2/`` -- the generic layer: every fmi2 entry point, the life cycle and checks of
  the pythonfmu flavour (:mod:`crane_fmi.slave_base`), FMU states, logging; the
  per-model interface is ``fmi2/fmu_model.h``;
* ``luff_hydraulics/``, ``crane_controller/`` -- the helper models, following
  :mod:`crane_parts` line by line;
* :mod:`crane_standalone.specs` -- which FMUs are built this way (one entry each);
* :mod:`crane_standalone.config_header` -- the per-FMU C header of value references
  and variables, written from the FMU's :mod:`crane_fmi.tables` table;
* :mod:`crane_standalone.model_description` -- the modelDescription.xml, from the
  same table through :func:`crane_fmi.model_description.complete_model_description`;
* :mod:`crane_standalone.builder` -- compiles linux64 and win64 binaries and writes
  ``dist/standalone/<Model>.fmu`` (``truck-crane build`` calls it).
"""
from pathlib import Path

#: The C sources of this package (fmi2/ and one folder per model).
C_SOURCES = Path(__file__).resolve().parent
