"""What real hosts hand the pythonfmu FMUs (issue 23, items 1-4): every valid form of
the resource URI, folders whose URI is percent-encoded, instance names that are not
UTF-8, and loggers that treat the message as a printf format. Each case runs in a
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
from crane_fmi import shim_build
from tools import c_compiler, need_tool

ROOT = Path(__file__).resolve().parent.parent
FMUS = tuple(cosim_build.FMUS)
OK, DISCARD, ERROR = 0, 2, 3


@pytest.fixture(scope="module")
def fmus(project_build):
    """{model name: FMU} of the three pythonfmu FMUs of the session's build."""
    return {name: project_build / f"{name}.fmu" for name in FMUS}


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


# ---- 3. instance names that are not UTF-8 -----------------------------------------------
def _out_of_range_parameter(fmu):
    """(value reference, value) of a Real parameter set above its maximum: the slave's
    refusal message starts with the instance name."""
    md = read_model_description(str(fmu))
    var = next(v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"
               and v.max is not None and float(v.max) < 1e300)
    return var.valueReference, float(var.max) * 10 + 1


@pytest.mark.parametrize("raw", [b"Kran_Gr\xf6\xdfe", b"ok\xe2\x82\xed\xa0\x80\xff"])
@pytest.mark.parametrize("name", FMUS)
def test_an_instance_name_that_is_not_utf8_is_taken_with_replacement(fmus, c_host, tmp_path, name, raw):
    # before: a segfault in pythonfmu's constructor (Py_BuildValue("s") fails, its
    # NULL result is released)
    unzipped = extract(fmus[name], tmp_path / "fmu")
    location = (unzipped / "resources").as_uri()
    record = run_c_host(c_host, fmus[name], unzipped, location, name=raw)
    assert record["rc"] == 0, record
    assert record.get("instantiate") == "ok" and record.get("step") == str(OK), record
    assert errors(record) == [], record
    # the slave knows the name decoded with replacement, as Python decodes it; the
    # host's logger gets its own name back
    refused = run_c_host(c_host, fmus[name], unzipped, location, name=raw,
                         values=[_out_of_range_parameter(fmus[name])])
    assert refused["rc"] == 0 and refused.get("step") == str(DISCARD), refused
    decoded = raw.decode("utf-8", errors="replace")
    assert any(m.startswith(f"{decoded}: ") and "outside" in m for m in errors(refused)), refused
    assert all(n == raw for n, _, _ in record["log"] + refused["log"]), (record, refused)


# ---- 4. messages reach a vfprintf logger with '%' escaped -------------------------------
@pytest.mark.parametrize("name", FMUS)
def test_a_percent_in_the_instance_name_reaches_a_printf_logger_as_text(fmus, c_host, tmp_path, name):
    # before: the slave's messages passed through pythonfmu unescaped: rc 139
    unzipped = extract(fmus[name], tmp_path / "fmu")
    record = run_c_host(c_host, fmus[name], unzipped, (unzipped / "resources").as_uri(), name=b"Cr%s%s%s%s%n%n",
                        values=[_out_of_range_parameter(fmus[name])])
    assert record["rc"] == 0, record
    assert record.get("instantiate") == "ok" and record.get("step") == str(DISCARD), record
    assert any(m.startswith("Cr%s%s%s%s%n%n: ") and "outside" in m for m in errors(record)), record


@pytest.mark.parametrize("name", FMUS)
def test_a_percent_in_the_extraction_folder_reaches_a_printf_logger_as_text(fmus, c_host, tmp_path, name):
    # the bundle check's refusal names the folder: without its digest file the
    # extraction is refused at initialization
    unzipped = extract(fmus[name], tmp_path / "p%s%s%n%n" / "fmu")
    missing = unzipped / "resources" / "bundle_digest.txt"
    missing.unlink()
    record = run_c_host(c_host, fmus[name], unzipped, (unzipped / "resources").as_uri())
    assert record["rc"] == 0, record
    assert record.get("instantiate") == "ok" and record.get("step") == str(DISCARD), record
    assert any(f"{missing} is missing" in m for m in errors(record)), record


def _valgrind_records(text):
    """[(kind, frames)] of the error records in valgrind's output."""
    import re
    records, current = [], None
    for line in text.splitlines():
        match = re.match(r"==\d+== ?(.*)$", line)
        body = match.group(1).strip() if match else None
        if body is None:
            continue
        if re.match(r"(Invalid|Conditional|Use of|Syscall|Mismatched|Source and destination|Argument)", body):
            current = (body, [])
            records.append(current)
        elif current is not None and re.match(r"(at|by) 0x", body):
            current[1].append(body)
        elif not body:
            current = None
    return records


def test_the_shim_s_instantiate_and_logging_are_clean_under_valgrind(fmus, c_host, tmp_path):
    """A URI with localhost and a trailing slash, a name neither UTF-8 nor free of '%',
    and the slave's refusal messages, through the shim under valgrind. Python and the
    dynamic loader have reports of their own; none may start in the shim or the host,
    and nothing may write or free wrongly."""
    valgrind = need_tool("valgrind", why="runs the shim under memcheck")
    unzipped = extract(fmus["LuffHydraulics"], tmp_path / "fmu")
    md = read_model_description(str(fmus["LuffHydraulics"]))
    binary = unzipped / "binaries" / "linux64" / "LuffHydraulics.so"
    vr, value = _out_of_range_parameter(fmus["LuffHydraulics"])
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME")}
    env.update(PYTHONMALLOC="malloc", PYTHONPATH=os.pathsep.join(p for p in sys.path if p and os.path.isdir(p)))
    proc = subprocess.run([valgrind, "--num-callers=40", "--leak-check=no", str(c_host), str(binary),
                           "file://localhost" + quote(str(unzipped / "resources")) + "/", md.guid,
                           b"Cr%s%n\xf6".hex(), f"{vr}={value}"], capture_output=True, env=env, timeout=600)
    out, report = proc.stdout.decode(errors="replace"), proc.stderr.decode(errors="replace")
    assert proc.returncode == 0 and "instantiate: ok" in out and "step: 2" in out, (out[-2000:], report[-3000:])
    system = ("libc.so", "vgpreload", "ld-linux", "rtld", "dl-", "libstdc++")
    ours = []
    for kind, frames in _valgrind_records(report):
        first = next((f for f in frames if not any(x in f for x in system)), "")
        if kind.startswith(("Invalid write", "Invalid free", "Mismatched", "Source and destination")) \
                or "LuffHydraulics.so" in first or "host_forms_host" in first:
            ours.append((kind, frames[:8]))
    assert not ours, ours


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


def test_utf8_checks_and_repairs_as_python_decodes(strings_check):
    import random
    rng = random.Random(7)
    pieces = [bytes([b]) for b in range(1, 256)] + [b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b"\xe0\x80\x80",
                                                    b"\xc0\xaf", b"\xf0\x9f\x98\x80", b"\xe2\x82\xac", b"\xc3\xa9"]
    samples = [b"Kran_Gr\xf6\xdfe", b"ok\xe2\x82", b"\xff", b""] + [
        b"".join(rng.choice(pieces) for _ in range(rng.randint(1, 8))) for _ in range(3000)]
    cases = [("valid", s) for s in samples] + [("repair", s) for s in samples]
    answers = strings_check(cases)
    valid, repaired = answers[:len(samples)], answers[len(samples):]
    for s, v, r in zip(samples, valid, repaired):
        try:
            s.decode("utf-8")
            strict = "1"
        except UnicodeDecodeError:
            strict = "0"
        assert v == strict, (s, v)
        assert r == s.decode("utf-8", errors="replace").encode("utf-8").hex(), (s, r)


def test_percent_escaping_prints_the_message_through_printf(strings_check):
    samples = [b"", b"%", b"%%", b"100% sure", b"Cr%s%s%s%s%n%n", b"%20%25%", "Gr\u00f6\u00dfe %d".encode()]
    for s, answer in zip(samples, strings_check([("escape", s) for s in samples])):
        escaped = bytes.fromhex(answer)
        assert escaped == s.replace(b"%", b"%%"), (s, escaped)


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
