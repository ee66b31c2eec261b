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
    return {k: m for k, m in sys.modules.items() if k.split(".")[0] in PROJECT_PACKAGES}


HOST_MODULES = _import_host_packages()
HOST_PATH = list(sys.path)


def _restore_host_modules():
    for k in [k for k in sys.modules if k.split(".")[0] in PROJECT_PACKAGES]:
        del sys.modules[k]
    sys.modules.update(HOST_MODULES)
    sys.path[:] = HOST_PATH


@pytest.fixture(autouse=True)
def _host_modules_restored():
    """Each test starts and ends with this process's own project modules."""
    _restore_host_modules()
    yield
    _restore_host_modules()
