import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "fmu_src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import importlib  # noqa: E402
import pkgutil  # noqa: E402

import pytest  # noqa: E402

PROJECT_PACKAGES = ("truck_crane", "crane_fmi", "crane_parts", "crane_cosim", "crane_report")


def _import_host_packages():
    """Import every project module from the source tree now, before any test builds or
    loads an FMU (pythonfmu swaps these for the FMU's bundled copies, in folders that are
    deleted later)."""
    for top in PROJECT_PACKAGES:
        pkg = importlib.import_module(top)
        for m in pkgutil.walk_packages(pkg.__path__, top + "."):
            if ".derivation" in m.name or m.name.endswith("__main__"):
                continue                       # sympy-heavy / command entry points
            importlib.import_module(m.name)


_import_host_packages()
from crane_fmi.pythonfmu_compat import HostModules  # noqa: E402
from project_build import project_build  # noqa: E402,F401  (the session's one build)

#: this process's own project modules and sys.path (a pythonfmu 0.7.0 workaround:
#: crane_fmi.pythonfmu_compat.HostModules says which behaviour it answers)
HOST = HostModules(PROJECT_PACKAGES, path=True)


@pytest.fixture(autouse=True)
def _host_modules_restored():
    """Each test starts and ends with this process's own project modules."""
    HOST.restore()
    yield
    HOST.restore()
