"""Session fixture shared by the CLI and sweep tests: the session's TruckCrane FMU."""
import pytest

from project_build import build_project


@pytest.fixture(scope="session")
def crane_fmu(tmp_path_factory):
    """The pythonfmu TruckCrane.fmu of the session's one build (tests/project_build.py)."""
    return build_project(tmp_path_factory.getbasetemp()) / "TruckCrane.fmu"
