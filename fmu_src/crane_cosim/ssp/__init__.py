"""SSP 1.0 systems: reading, validation, fixed-step masters and engines.

Public API
----------
run_ssp
    Simulate a package (or one of its variants) with the fmpy engine (Jacobi
    or Gauss-Seidel master), with Ecos or with libcosim; returns a NumPy
    structured array and optionally writes CSV.
main_ssp
    Command line (``python -m crane_cosim.ssp run FILE.ssp``).
open_package, plan_system
    Read and validate a package without simulating.
SSPError
    Raised for malformed packages; a subclass of ValueError.
"""

from .command_line import main_ssp
from .errors import SimulationInterrupted, SSPError
from .runner import run_ssp
from .ssd_reader import open_package
from .validation import plan_system

__all__ = ["run_ssp", "main_ssp", "open_package", "plan_system", "SSPError", "SimulationInterrupted"]
