"""Messages that say what happened (issue 23 item 13): a soft crane is called soft,
not tipping; a damaged parameter table is an error naming the file and the line, not
fmi2Fatal; a native library without the kernels' symbols falls back to the Python
kernels with one logged line. FMU behaviour through fmpy's FMU2Slave in a subprocess."""
import json
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from cli_fixtures import crane_fmu  # noqa: F401  (session fixture)
from standalone_truck_crane_lib import as_the_layer_logs, crane_fmus, flavour_dirs  # noqa: F401
from tools import c_compiler
from truck_crane.model import CraneModel
from truck_crane.parameters import PARAMETERS, resolve_parameters
from truck_crane.statics import SOFT_LIMIT, EquilibriumError, initial_state

TESTS = Path(__file__).resolve().parent
DRIVER = TESTS / "messages_driver.py"
#: every stiffness of the table at its minimum: the crane is soft, its supports all pressed
SOFT = {n: PARAMETERS[n].min for n in PARAMETERS if "stiffness" in n or "EI" in n or n.endswith("_EA")}


def drive(fmu, parameters=None):
    done = subprocess.run([sys.executable, str(DRIVER), str(fmu), json.dumps(parameters or {})],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def refusal(params) -> str:
    with pytest.raises(EquilibriumError) as exc:
        initial_state(CraneModel(resolve_parameters(params)))
    return str(exc.value)


# ---- the statics: soft is not tipping ------------------------------------------------------
def test_all_stiffnesses_at_their_minimum_say_soft_not_tip_over():
    assert len(SOFT) >= 10
    text = refusal(SOFT)
    assert "tip over" not in text and "the crane tips" not in text
    found = re.search(r"no side of supports has lifted \(it does not tip\) and support S\d is compressed "
                      r"(\S+) m: the structure is too soft for this load$", text)
    assert found, text
    assert float(found.group(1)) > SOFT_LIMIT


def test_a_soft_boom_names_the_boom():
    text = refusal({"boom.EI_vertical": PARAMETERS["boom.EI_vertical"].min})
    assert "(it does not tip) and the boom tip dips" in text and "in the luffing plane" in text, text


def test_an_overload_says_which_supports_lifted_off():
    # slew 0: the boom over the rear, so the front supports S0, S1 lift
    text = refusal({"load.mass": 40000.0})
    assert text.endswith("supports S0 and S1 (front) have lifted off: the crane tips"), text


def test_both_flavours_refuse_the_soft_crane_with_the_same_line(crane_fmus):  # noqa: F811
    lines = {}
    for flavour, fmu in crane_fmus.items():
        rec = drive(fmu, SOFT)
        errors = [m for s, m in rec["messages"] if s >= 3]
        assert errors and "too soft for this load" in errors[0] and "tip over" not in errors[0], rec
        assert not [m for s, m in rec["messages"] if s == 4]
        lines[flavour] = errors[0][errors[0].index("no static equilibrium"):]
    # the standalone layer writes control characters (scipy's message has a newline) as '?'
    assert as_the_layer_logs(lines["pythonfmu"]) == lines["standalone"]


# ---- a damaged parameter table --------------------------------------------------------------
def rewrite(fmu: Path, out: Path, change) -> Path:
    """A copy of ``fmu`` with each entry's bytes passed through ``change(name, data)``
    (None drops the entry)."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = change(info.filename, src.read(info.filename))
            if data is not None:
                dst.writestr(info, data)
    return out


def test_a_malformed_parameter_table_is_an_error_naming_file_and_line(crane_fmu, tmp_path):  # noqa: F811
    def damage(name, data):
        if name.endswith("data/ad16.toml.json"):      # the parse cache: the TOML is read
            return None
        if name.endswith("data/ad16.toml"):
            lines = data.decode().splitlines(True)
            lines[10] = "this is = = not toml\n"
            return "".join(lines).encode()
        return data
    rec = drive(rewrite(crane_fmu, tmp_path / "TruckCrane.fmu", damage))
    assert rec["calls"]["instantiate"] == 0, rec           # no NULL, no fmi2Fatal
    assert not [m for s, m in rec["messages"] if s == 4], rec["messages"]
    errors = [m for s, m in rec["messages"] if s == 3]
    assert errors, rec
    assert re.search(r"resources/truck_crane/data/ad16\.toml cannot be read: not valid TOML \(.*at line 11, "
                     r"column \d+\)\)", errors[0]), errors[0]
    assert "Traceback" not in errors[0] and "findClass" not in errors[0]
    assert rec["calls"]["doStep"] != 0                      # refused: the instance is in the error state


# ---- a native library without the kernels ---------------------------------------------------
def test_a_library_without_the_kernels_falls_back_to_python_with_one_line(crane_fmu, tmp_path):  # noqa: F811
    cc = c_compiler("makes the stand-in library")
    stub = tmp_path / "stub.so"
    (tmp_path / "stub.c").write_text("int crane_nothing(void) { return 0; }\n")
    subprocess.run([cc, "-shared", "-fPIC", "-o", str(stub), str(tmp_path / "stub.c")], check=True)
    swapped = []

    def swap(name, data):
        if re.match(r"resources/truck_crane/_native/libcrane_eom-linux_x86_64-\w+\.so$", name):
            swapped.append(name)
            return stub.read_bytes()
        return data
    rec = drive(rewrite(crane_fmu, tmp_path / "TruckCrane.fmu", swap))
    assert swapped, "the FMU carries no linux64 native kernel to replace"
    assert all(status == 0 for status in rec["calls"].values()), rec
    warnings = [m for s, m in rec["messages"] if s == 1]
    assert len(warnings) == 1 and not [m for s, m in rec["messages"] if s >= 2], rec["messages"]
    assert "lacks the symbols crane_generators" in warnings[0] and "the Python kernels run instead" in warnings[0]
    assert "undefined symbol" not in json.dumps(rec)
    assert any("python kernel" in m for s, m in rec["messages"] if s == 0)


# ---- a damaged ad16.toml in the installed package: the command line -------------------------
def test_a_damaged_installed_table_is_one_error_line_from_the_command_line(tmp_path):
    # the table is read when truck_crane.parameters is imported: before, every command
    # ended in a traceback (TOMLDecodeError)
    import shutil
    src = tmp_path / "fmu_src"
    shutil.copytree(Path(__file__).resolve().parent.parent / "fmu_src", src,
                    ignore=shutil.ignore_patterns("__pycache__", "_native", "*.so"))
    table = src / "truck_crane" / "data" / "ad16.toml"
    lines = table.read_text().splitlines()
    lines[10] = "this is not = = toml"
    table.write_text("\n".join(lines) + "\n")
    env = dict(os.environ, PYTHONPATH=str(src), TRUCK_CRANE_NATIVE_BUILD="0")
    done = subprocess.run([sys.executable, "-m", "crane_cosim", "params", "load.mass"], capture_output=True,
                          text=True, cwd=tmp_path, env=env, timeout=120)
    assert done.returncode == 1, (done.returncode, done.stderr)
    err = done.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in done.stderr, done.stderr
    assert re.match(r"error: the parameter table .*ad16\.toml cannot be read: not valid TOML \(.*at line 11, "
                    r"column \d+\)\); reinstall", err[0]), err[0]
