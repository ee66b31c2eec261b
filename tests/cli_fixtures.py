"""Session fixture shared by the CLI and sweep tests: the TruckCrane FMU built once."""
import importlib.util
from pathlib import Path

import pytest

from crane_cosim.fmu_run import project_modules_kept

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def crane_fmu(tmp_path_factory):
    # the in-process build swaps the project modules for the build folder's copies:
    # keep this process's own (later imports would find a deleted folder)
    spec = importlib.util.spec_from_file_location("build_fmu_script_cli", ROOT / "build_fmu.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    dest = tmp_path_factory.mktemp("cli_dist")
    with project_modules_kept():
        assert script.main(["--only", "TruckCrane", "--dest", str(dest)]) == 0
    return dest / "TruckCrane.fmu"
