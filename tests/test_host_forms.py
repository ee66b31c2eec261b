"""What real hosts hand the pythonfmu FMUs (issue 23, items 1-2): every valid form of
the resource URI and folders whose URI is percent-encoded. Each case runs in a
subprocess: today's failure was a crash of the host."""
import json
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path
from urllib.parse import quote

import pytest
from fmpy import read_model_description

from crane_cosim import build as cosim_build
from crane_fmi import pythonfmu_compat, shim_build
from crane_fmi.builder import build_fmu
from tools import c_compiler

ROOT = Path(__file__).resolve().parent.parent
FMUS = tuple(cosim_build.FMUS)
OK, DISCARD, ERROR = 0, 2, 3


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """{model name: FMU} of the three pythonfmu FMUs, built as `truck-crane build` does."""
    dest = tmp_path_factory.mktemp("host_forms_dist")
    out = {}
    for name, (script, packages) in cosim_build.FMUS.items():
        with pythonfmu_compat.project_modules_kept():
            out[name] = build_fmu(script, dest, project_files=packages, quiet=True)
    return out


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    cc = c_compiler("builds the C host of these tests")
    exe = tmp_path_factory.mktemp("host_forms_host") / "host_forms_host"
    subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                    str(ROOT / "tests" / "host_forms_host.c"), "-ldl"], check=True)
    return exe


def extract(fmu, folder: Path) -> Path:
    folder.mkdir(parents=True)
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return folder


def run_c_host(c_host, fmu, unzipped: Path, location: str, name: bytes = b"c_host", values=(), env=None):
    """The C host's record: instantiate ("ok"/"NULL"), init and step statuses, the
    log as [(name bytes, status, message)], the exit status."""
    md = read_model_description(str(fmu))
    binary = unzipped / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    host_env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME")}
    host_env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p and os.path.isdir(p))
    host_env.update(env or {})
    proc = subprocess.run([str(c_host), str(binary), location, md.guid, name.hex(),
                           *(f"{vr}={v}" for vr, v in values)], capture_output=True, env=host_env, timeout=180)
    record = {"rc": proc.returncode, "log": [], "stderr": proc.stderr.decode(errors="replace")[-3000:]}
    for line in proc.stdout.decode("utf-8", errors="surrogateescape").splitlines():
        key, _, value = line.partition(": ")
        if key == "log":
            head, _, message = value.partition("] ")
            hexname, status = head.lstrip("[").split(" ")
            record["log"].append((bytes.fromhex(hexname), int(status), message))
        else:
            record[key] = value
    return record


def errors(record):
    return [m for _, status, m in record["log"] if status >= ERROR]


# ---- 1. every valid form of a file URI -------------------------------------------------
def _every_byte_encoded(path: str) -> str:
    return "file://" + "".join(c if c == "/" else "".join(f"%{b:02X}" for b in c.encode()) for c in path)


URI_FORMS = {
    "file:/// with a trailing slash (fmusim)": lambda p: Path(p).as_uri() + "/",
    "file:/ (no authority)": lambda p: "file:" + quote(p),
    "file://localhost/": lambda p: "file://localhost" + quote(p),
    "every character percent-encoded": _every_byte_encoded,
    "upper-case scheme and host, two trailing slashes": lambda p: "FILE://LocalHost" + quote(p) + "//",
    "a plain path (not a URI)": lambda p: p,
}


@pytest.mark.parametrize("form", list(URI_FORMS))
@pytest.mark.parametrize("name", FMUS)
def test_every_valid_form_of_the_resource_uri_starts_the_fmu(fmus, c_host, tmp_path, name, form):
    # before: a trailing slash was refused ("... is not bundled in this FMU (.../resources/)"),
    # file:/ and file://localhost/ crashed the host (rc 139): pythonfmu strips only "file://"
    unzipped = extract(fmus[name], tmp_path / "fmu")
    record = run_c_host(c_host, fmus[name], unzipped, URI_FORMS[form](str(unzipped / "resources")))
    assert record["rc"] == 0, record
    assert record.get("instantiate") == "ok" and record.get("step") == str(OK), record
    assert errors(record) == [], record


def test_a_trailing_slash_starts_the_fmu_without_the_shim_too(fmus, c_host, tmp_path):
    """pythonfmu's own library as the binary (a platform built without a compiler):
    it hands the slave the folder with its trailing slash; the bundle guard takes it."""
    unzipped = extract(fmus["LuffHydraulics"], tmp_path / "fmu")
    binaries = unzipped / "binaries" / "linux64"
    shutil.copy(binaries / "libpythonfmu-export.so", binaries / "LuffHydraulics.so")
    record = run_c_host(c_host, fmus["LuffHydraulics"], unzipped, (unzipped / "resources").as_uri() + "/",
                        env={"LD_PRELOAD": str(shim_build.libpython_path())})
    assert record["rc"] == 0 and record.get("instantiate") == "ok", record
    assert record.get("step") == str(OK) and errors(record) == [], record


@pytest.mark.parametrize("location, why", [
    ("http://example.com/resources", "file URI"),
    ("file://otherhost/tmp/resources", "otherhost"),
    ("file:///tmp/a%2/resources", "percent"),
    ("file:///tmp/a%00b/resources", "percent"),
    ("file:relative/resources", "absolute"),
])
def test_a_location_that_is_not_a_local_folder_is_refused_with_null_and_a_message(fmus, c_host, tmp_path,
                                                                                  location, why):
    unzipped = extract(fmus["LuffHydraulics"], tmp_path / "fmu")
    record = run_c_host(c_host, fmus["LuffHydraulics"], unzipped, location)
    assert record["rc"] == 0, record
    assert record.get("instantiate") == "NULL", record
    assert any("fmi2Instantiate" in m and why in m for m in errors(record)), record


# ---- 2. folders whose URI fmpy percent-encodes ------------------------------------------
FMPY_HOST = textwrap.dedent("""
    import json, os, sys
    from ctypes import byref
    from fmpy import calloc, free, read_model_description
    from fmpy.logging import addLoggerProxy
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    fmu, unzipped = sys.argv[1], sys.argv[2]
    md = read_model_description(fmu)
    messages = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: messages.append((status, msg.decode())))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))            # as simulate_fmu: the message formatted as printf does
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="fmpy_host")
    record = {"instantiate": "ok", "steps": []}
    try:
        s.instantiate(callbacks=cb, loggingOn=True)         # resourceLocation: Path.as_uri()
    except Exception as exc:
        record["instantiate"] = f"refused: {exc}"
    else:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        for k in range(10):
            try:
                s.doStep(0.01 * k, 0.01)
                record["steps"].append(0)
            except FMICallException as exc:
                record["steps"].append(exc.status)
        s.terminate()
        s.fmi2FreeInstance(s.component)
    record["messages"] = messages
    print(json.dumps(record))
    sys.stdout.flush()
    os._exit(0)
    """)


def run_fmpy_host(fmu, unzipped: Path, tmp_path: Path):
    script = tmp_path / "fmpy_host.py"
    script.write_text(FMPY_HOST)
    proc = subprocess.run([sys.executable, str(script), str(fmu), str(unzipped)], capture_output=True, text=True,
                          timeout=180, cwd=tmp_path)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-3000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("folder", ["My Project (copy)", "José", "a+b", "100% sure", "#1?x;y=z"])
@pytest.mark.parametrize("name", FMUS)
def test_fmpy_runs_the_fmu_extracted_where_its_uri_is_percent_encoded(fmus, tmp_path, name, folder):
    # before: pythonfmu decoded only %20, did not find slavemodule.txt and called a NULL
    # class: the host segfaulted (rc 139)
    unzipped = extract(fmus[name], tmp_path / folder / "fmu")
    assert "%" in (unzipped / "resources").as_uri()
    record = run_fmpy_host(fmus[name], unzipped, tmp_path)
    assert record["instantiate"] == "ok" and record["steps"] == [OK] * 10, record
    assert [m for s, m in record["messages"] if s >= ERROR] == [], record


@pytest.mark.parametrize("damage, words", [
    ("no slavemodule.txt", "slavemodule.txt"),
    ("empty slavemodule.txt", "slavemodule.txt"),
    ("no slave module", ".py"),
    ("%20 in the folder name", "%20"),
])
def test_a_bundle_pythonfmu_cannot_read_is_refused_with_null_and_a_message(fmus, tmp_path, damage, words):
    # before: the host segfaulted in pythonfmu's constructor (a NULL class called)
    folder = tmp_path / ("a%20b" if damage.startswith("%20") else "plain") / "fmu"
    unzipped = extract(fmus["LuffHydraulics"], folder)
    slavemodule = unzipped / "resources" / "slavemodule.txt"
    if damage == "no slavemodule.txt":
        slavemodule.unlink()
    elif damage == "empty slavemodule.txt":
        slavemodule.write_text("")
    elif damage == "no slave module":
        (unzipped / "resources" / f"{slavemodule.read_text().strip()}.py").unlink()
    record = run_fmpy_host(fmus["LuffHydraulics"], unzipped, tmp_path)
    assert record["instantiate"].startswith("refused"), record
    refusals = [m for s, m in record["messages"] if s >= ERROR and "fmi2Instantiate" in m]
    assert refusals and words in refusals[0], record


# ---- the shim's string handling, against Python's, under ASan and UBSan -------------------
@pytest.fixture(scope="module")
def strings_check(tmp_path_factory):
    """Run tests/host_strings_check.c (the shim's host_strings.c, with ASan and UBSan)
    on [(mode, bytes)]: one answer line per case."""
    cc = c_compiler("builds the shim's string functions with sanitizers")
    exe = tmp_path_factory.mktemp("host_strings") / "host_strings_check"
    src = shim_build.SHIM_SRC
    subprocess.run([cc, "-std=c99", "-g", "-O1", "-Wall", "-Wextra", "-Werror", "-fsanitize=address,undefined",
                    "-fno-sanitize-recover=all", "-I", str(src), str(src / "host_strings.c"),
                    str(ROOT / "tests" / "host_strings_check.c"), "-o", str(exe)], check=True)

    def run(cases):
        proc = subprocess.run([str(exe)], input="".join(f"{mode} {arg.hex()}\n" for mode, arg in cases).encode(),
                              capture_output=True, timeout=120,
                              env=dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0"))
        assert proc.returncode == 0, proc.stderr[-3000:]
        lines = proc.stdout.decode("utf-8", errors="replace").split("\n")[:-1]    # a why may hold a CR
        assert len(lines) == len(cases), proc.stdout[-2000:]
        return lines
    return run


def _folder_names(n=150, seed=23):
    import random
    rng = random.Random(seed)
    alphabet = "abcXYZ09 %+#?;=&()[]{}!$'~,@:\\-_.éß€😀\u00a0\t"
    return [f"/tmp/{''.join(rng.choice(alphabet) for _ in range(rng.randint(1, 12)))}/fmu/resources"
            for _ in range(n)] + ["/", "/tmp/My Project (copy)/resources", "/tmp/José/resources", "/tmp/a+b/r"]


def test_every_uri_form_of_a_folder_decodes_to_the_folder(strings_check):
    cases, expected = [], []
    for folder in _folder_names():
        for make in URI_FORMS.values():
            cases.append(("folder", make(folder).encode()))
            expected.append(folder.encode().hex())
    answers = strings_check(cases)
    wrong = [(c, a) for c, a, e in zip(cases, answers, expected) if a != e]
    assert not wrong, wrong[:5]


@pytest.mark.parametrize("location, why", [
    ("", "names no folder"), ("file://", "names no folder"), ("file://localhost", "names no folder"),
    ("file://server/share/r", "host \"server\""), ("https://example.com/r", "not a file URI"),
    ("fmi2://x", "not a file URI"), ("file:r", "not an absolute"), ("file:///a%zz", "malformed"),
    ("file:///a%2", "malformed"), ("file:///a%", "malformed"), ("file:///a%00b", "malformed"),
])
def test_a_location_naming_no_local_folder_is_refused_with_why(strings_check, location, why):
    answer, = strings_check([("folder", location.encode())])
    assert answer.startswith("NULL ") and why in answer, answer


def test_a_folder_pythonfmu_cannot_read_is_named_with_why(strings_check, tmp_path):
    def bundle(name, slavemodule=b"slave_x\n", module="slave_x.py"):
        folder = os.path.join(os.fsencode(tmp_path), name)
        os.makedirs(folder)
        if slavemodule is not None:
            with open(os.path.join(folder, b"slavemodule.txt"), "wb") as f:
                f.write(slavemodule)
        if module:
            open(os.path.join(folder, os.fsencode(module)), "wb").close()
        return folder
    cases = {
        "good": (bundle(b"good"), "0"),
        "no newline": (bundle(b"bare", b"slave_x"), "0"),
        "no slavemodule.txt": (bundle(b"none", None), "slavemodule.txt does not exist"),
        "empty slavemodule.txt": (bundle(b"empty", b""), "names no slave module"),
        "CRLF (pythonfmu keeps the CR)": (bundle(b"crlf", b"slave_x\r\n"), "slave_x\r.py does not exist"),
        "no module": (bundle(b"nomodule", module=None), "slave_x.py does not exist"),
        "%20": (bundle(b"a%20b"), "%20"),
        "not UTF-8": (bundle(b"Gr\xf6\xdfe"), "is not UTF-8"),
    }
    answers = strings_check([("readable", folder) for folder, _ in cases.values()])
    for (case, (_, words)), answer in zip(cases.items(), answers):
        assert (answer == "0") if words == "0" else (answer.startswith("NULL ") and words in answer), (case, answer)
