"""crane_fmi.pythonfmu_compat: pythonfmu 0.7.0's workarounds in one module.

The three slaves carry one line where the bootstrap goes; the builder writes the one
template (SLAVE_BOOTSTRAP) there; the version check refuses another pythonfmu."""
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

from crane_cosim import build as cosim_build
from crane_cosim import console, fmu_run
from crane_fmi import pythonfmu_compat as compat
from crane_fmi.builder import FMU_SRC, build_fmu

SLAVES = sorted((FMU_SRC / "crane_fmi" / "slaves").glob("*_slave.py"))


@pytest.fixture(scope="module")
def built(project_build):
    """{slave script: FMU} for the three FMUs of the session's build (tests/project_build.py)."""
    return {Path(script).resolve(): project_build / f"{name}.fmu" for name, (script, _) in cosim_build.FMUS.items()}


def _slave_module(fmu) -> str:
    zf = zipfile.ZipFile(fmu)
    return zf.read(f"resources/{zf.read('resources/slavemodule.txt').decode()}.py").decode()


def test_the_three_slaves_hold_one_bootstrap_line_and_no_bootstrap_code():
    assert len(SLAVES) == 3, SLAVES
    for script in SLAVES:
        lines = script.read_text().splitlines(keepends=True)
        assert lines.count(compat.BOOTSTRAP_LINE) == 1, script
        text = "".join(lines)
        for code in ("spec_from_file_location", "drop_foreign_modules", "sys.path[0]", "ReusedSlaveClass"):
            assert code not in text, (script, code)


def test_each_fmu_runs_the_one_template_in_place_of_the_line(built):
    assert sorted(built) == [s.resolve() for s in SLAVES]
    for script, fmu in built.items():
        module = _slave_module(fmu)
        assert module.count(compat.SLAVE_BOOTSTRAP) == 1, fmu
        assert compat.BOOTSTRAP_LINE not in module, fmu
        # the rest of the module is the slave script as written
        assert module.replace(compat.SLAVE_BOOTSTRAP, compat.BOOTSTRAP_LINE) == script.read_text(), fmu
        names = zipfile.ZipFile(fmu).namelist()
        assert "resources/crane_fmi/pythonfmu_compat.py" in names, fmu
        assert "resources/crane_fmi/bundle_guard.py" not in names, fmu


def test_write_bootstrap_takes_one_line_or_none():
    plain = "import os\nx = 1\n"
    assert compat.write_bootstrap(plain) == plain
    one = "'''doc'''\n" + compat.BOOTSTRAP_LINE + "x = 1\n"
    assert compat.write_bootstrap(one) == "'''doc'''\n" + compat.SLAVE_BOOTSTRAP + "x = 1\n"
    with pytest.raises(ValueError, match="2 bootstrap lines"):
        compat.write_bootstrap(compat.BOOTSTRAP_LINE * 2)


def test_the_source_tree_bootstrap_guards_nothing():
    import importlib.util
    for script in SLAVES:
        spec = importlib.util.spec_from_file_location(f"compat_probe_{script.stem}", script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        classes = [c for c in vars(module).values() if isinstance(c, type) and c.__module__ == module.__name__
                   and "bundle_guard" in vars(c)]
        assert len(classes) == 1, script
        assert classes[0].bundle_guard is None and classes[0].bundle_problem == "", script
        assert type(classes[0]).__name__ == "ABCMeta", script     # not ReusedSlaveClass


def test_another_pythonfmu_version_is_refused_before_anything_is_built(tmp_path, monkeypatch):
    assert compat.check_version() == "0.7.0"
    with pytest.raises(compat.UnsupportedPythonfmu, match=r"pythonfmu 0\.8\.0 is installed.*0\.7\.0"):
        compat.check_version("0.8.0")
    import pythonfmu
    monkeypatch.setattr(pythonfmu, "__version__", "0.6.9")
    with pytest.raises(compat.UnsupportedPythonfmu, match=r"pythonfmu 0\.6\.9 is installed"):
        build_fmu(SLAVES[0], tmp_path / "dist", quiet=True)
    assert not (tmp_path / "dist").exists()


def test_the_host_side_workarounds_are_the_compat_module_s():
    assert fmu_run.project_modules_kept is compat.project_modules_kept
    assert console.exit_process is compat.exit_process


def test_host_modules_are_put_back_with_sys_path():
    import crane_fmi.units as units
    saved = compat.HostModules(("crane_fmi",), path=True)
    sys.modules["crane_fmi.units"] = stand_in = type(sys)("crane_fmi.units")
    sys.modules["crane_fmi.compat_probe_extra"] = type(sys)("crane_fmi.compat_probe_extra")
    sys.path.insert(0, "/nonexistent/resources")
    saved.restore()
    assert sys.modules["crane_fmi.units"] is units and stand_in is not units
    assert "crane_fmi.compat_probe_extra" not in sys.modules
    assert "/nonexistent/resources" not in sys.path
    with compat.project_modules_kept(("crane_fmi",)):
        sys.modules["crane_fmi.units"] = stand_in
    assert sys.modules["crane_fmi.units"] is units


def test_exit_process_runs_exit_handlers_and_flushes(tmp_path):
    code = textwrap.dedent("""
        import atexit, sys
        from crane_fmi.pythonfmu_compat import exit_process
        atexit.register(lambda: print("handler ran"))
        sys.stdout.write("unflushed ")
        exit_process(7)
        print("not reached")
        """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ, PYTHONPATH=str(FMU_SRC)))
    assert out.returncode == 7, out
    assert out.stdout == "unflushed handler ran\n", out.stdout


MISSING_COMPAT = """
import json, os, sys, glob
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
fmu = sys.argv[1]
d = extract(fmu)
for f in glob.glob(os.path.join(d, "resources", "crane_fmi", "**", "pythonfmu_compat*"), recursive=True):
    os.unlink(f)
md = read_model_description(fmu)
messages = []
cb = fmi2CallbackFunctions()
cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: messages.append(msg.decode()))
cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
statuses = []
for i in range(2):       # the second instantiation runs the slave module again
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=f"probe{i}")
    s.instantiate(callbacks=cb, loggingOn=True)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    try:
        s.doStep(0.0, 0.01)
        statuses.append(0)
    except FMICallException as exc:
        statuses.append(exc.status)
    s.terminate()
    s.freeInstance()
print(json.dumps({"statuses": statuses, "messages": messages}))
sys.stdout.flush()
os._exit(0)
"""


def test_without_the_compat_module_the_fmu_refuses_to_step_and_does_not_crash(built, tmp_path):
    import json
    fmu = next(f for s, f in built.items() if s.name == "luff_hydraulics_slave.py")
    script = tmp_path / "missing_compat.py"
    script.write_text(MISSING_COMPAT)
    out = subprocess.run([sys.executable, str(script), str(fmu)], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    record = json.loads(out.stdout.strip().splitlines()[-1])
    assert record["statuses"] == [2, 2], record         # fmi2Discard, both times
    refusals = [m for m in record["messages"] if "crane_fmi/pythonfmu_compat.py is not bundled in this FMU" in m]
    assert len(refusals) >= 2 and all("probe" in m for m in refusals), record
