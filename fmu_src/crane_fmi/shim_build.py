"""Put the C shim (``shim_src/fmi2_shim.c``) in front of pythonfmu's export library.

pythonfmu 0.7.0 ships its C++ wrapper as ``binaries/<platform>/<modelIdentifier>``.
:func:`install_shim` moves that library to its own name beside it
(:data:`INNER`) and compiles the shim, with the FMU's GUID compiled in, as
``<modelIdentifier>.so`` / ``.dll``. The shim forwards every fmi2 function to
pythonfmu and adds the GUID check, NULL-argument checks, String calls answered
without pythonfmu, no calls after an ``fmi2Fatal``, the resource URI and instance
name made readable for pythonfmu, '%' escaped in the slave's messages and, on Linux,
libpython loaded globally so that a host without Python needs no ``LD_PRELOAD`` (see
the C sources).

Compilers are the native kernel's (:func:`truck_crane.native_build.c_compiler`,
:func:`~truck_crane.native_build.mingw_compiler`): the host's gcc/cc for linux64
(only when building on x86-64 Linux) and mingw-w64 for win64. Where one is
missing, that platform keeps pythonfmu's library unshimmed: the FMU still works
in Python hosts, without the shim's checks; :func:`install_shim` says so through
``warn``. Build time only: not bundled into FMUs.
"""
from __future__ import annotations

import os
import platform as _platform
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Callable, Dict, List

# imported now: while FMUs are built, crane_fmi in sys.modules can be an FMU's bundled
# copy, which lacks the build-only modules
from truck_crane.native_build import c_compiler, mingw_compiler

SHIM_SRC = Path(__file__).resolve().parent / "shim_src"
#: platform folder -> (library suffix, the name pythonfmu's library gets beside the shim;
#: the C source loads it by that name: INNER_NAME)
INNER = {"linux64": (".so", "libpythonfmu-export.so"), "win64": (".dll", "pythonfmu-export.dll")}
CFLAGS = ("-O2", "-std=c99", "-Wall", "-Wextra")    # the suite also compiles it with -Werror
_PLATFORM_FLAGS = {"linux64": ("-fPIC", "-fvisibility=hidden", "-pthread"),
                   "win64": ("-static-libgcc",)}       # no libgcc DLL to ship beside it
_LIBS = {"linux64": ("-ldl", "-lm"), "win64": ()}
#: C sources per platform: the fast path (steps without Python) is Linux only
_SOURCES = {"linux64": ("fmi2_shim.c", "host_strings.c", "fast_path.c", "process_lock.c"),
            "win64": ("fmi2_shim.c", "host_strings.c", "process_lock.c")}


def compiler(platform: str) -> str | None:
    """Path of the compiler for ``platform`` (``linux64`` or ``win64``), or None."""
    if platform == "win64":
        return mingw_compiler()
    if platform == "linux64" and sys.platform.startswith("linux") and _platform.machine() in ("x86_64", "AMD64"):
        return c_compiler()
    return None


def libpython_path() -> Path:
    """Shared ``libpython`` of the running interpreter.

    Raises
    ------
    FileNotFoundError
        If the interpreter was built without a shared library (``--enable-shared``).
    """
    names = [sysconfig.get_config_var(k) for k in ("INSTSONAME", "LDLIBRARY")]
    dirs = [sysconfig.get_config_var(k) for k in ("LIBDIR", "LIBPL")] + [sys.base_prefix + "/lib"]
    for name in filter(None, names):
        for d in filter(None, dirs):
            candidate = Path(d) / name
            if candidate.is_file() and candidate.suffix != ".a":
                return candidate
    raise FileNotFoundError(f"no shared libpython found (looked for {names} in {dirs}); "
                            "the interpreter must be built with --enable-shared")


def libpython_names() -> tuple[str, str]:
    """(path, soname) of the building interpreter's shared libpython, which the Linux
    shim loads when the host has no Python; the soname alone is tried where the path
    does not exist (another machine). Both the soname when there is no shared
    library (a static interpreter: the path then names nothing)."""
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    try:
        return str(libpython_path()), soname
    except FileNotFoundError:
        return soname, soname


def _c_string(text: str) -> str:
    """``text`` as a C string literal (non-printable and non-ASCII bytes as octal)."""
    out = []
    for b in text.encode():
        c = chr(b)
        out.append(c if 0x20 <= b < 0x7f and c not in '"\\?' else f"\\{b:03o}")
    return '"' + "".join(out) + '"'


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "crane_fmi"


def _shim_objects(platform: str, cc: str, tmp: Path) -> List[Path]:
    """The shim's object files for ``platform`` (:data:`_SOURCES`)."""
    return [_shim_object(platform, cc, tmp, source) for source in _SOURCES[platform]]


def _shim_object(platform: str, cc: str, tmp: Path, source: str) -> Path:
    """The object file of shim source ``source`` for ``platform``, compiled once per
    sources, flags, compiler and libpython and kept in the user cache (``tmp`` if that
    is not writable): the FMU's GUID is linked in separately."""
    import hashlib
    path, soname = libpython_names()
    config = f"#define SHIM_LIBPYTHON {_c_string(path)}\n#define SHIM_LIBPYTHON_SONAME {_c_string(soname)}\n"
    flags = [*CFLAGS, *_PLATFORM_FLAGS[platform]]
    h = hashlib.sha256("\0".join([config, cc, *flags]).encode())
    for src in sorted(SHIM_SRC.glob("*.[ch]")):
        h.update(src.read_bytes())
    name = f"{Path(source).stem}-{platform}-{h.hexdigest()[:16]}.o"
    for directory in (_cache_dir(), tmp):
        obj = directory / name
        if obj.is_file():
            return obj
        try:
            directory.mkdir(parents=True, exist_ok=True)
            work = Path(tempfile.mkdtemp(prefix=".shim-", dir=directory))
        except OSError:
            continue
        try:
            (work / "shim_config.h").write_text(config)
            _run([cc, *flags, "-c", "-I", str(work), "-I", str(SHIM_SRC), str(SHIM_SRC / source),
                  "-o", str(work / name)], platform)
            os.replace(work / name, obj)    # atomic: a parallel build never sees half a file
        finally:
            shutil.rmtree(work, ignore_errors=True)
        return obj
    raise OSError(f"no writable directory for the {platform} shim's object file")


def _run(cmd: list, platform: str) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise OSError(f"compiling the FMU's {platform} shim failed:\n{' '.join(cmd)}\n{res.stderr}")


def _identity_source(guid: str, value_references: Dict[str, List[int]]) -> str:
    """The per-FMU C source linked into the shim: its GUID and, per type, the sorted
    value references of its model description (the shim answers a reference that is
    not among them with fmi2Error: pythonfmu cannot refuse it)."""
    lines = [f"const char shim_guid[] = {_c_string(guid)};"]
    for kind in ("Real", "Integer", "Boolean"):
        refs = sorted(set(value_references.get(kind, ())))
        body = ", ".join(str(r) for r in refs) or "0"
        lines.append(f"const unsigned int shim_vr_{kind.lower()}[] = {{{body}}};")
        lines.append(f"const unsigned long shim_n_vr_{kind.lower()} = {len(refs)};")
    return "\n".join(lines) + "\n"


def compile_shim(platform: str, guid: str, target: Path, cc: str,
                 value_references: Dict[str, List[int]] | None = None) -> None:
    """Link the shim for ``platform`` with ``guid`` as its GUID and the model
    description's ``value_references`` (type name -> list) into ``target``.

    Raises
    ------
    OSError
        The compiler failed (its message included).
    """
    with tempfile.TemporaryDirectory(prefix="crane_shim_") as tmp:
        objects = _shim_objects(platform, cc, Path(tmp))
        source = Path(tmp) / "guid.c"
        source.write_text(_identity_source(guid, value_references or {}))
        _run([cc, *CFLAGS, *_PLATFORM_FLAGS[platform], "-shared", "-s", str(source), *map(str, objects),
              "-o", str(target), *_LIBS[platform]], platform)


def _identity(model_description: bytes) -> tuple[str, str, Dict[str, List[int]]]:
    root = ET.fromstring(model_description)
    refs: Dict[str, List[int]] = {}
    for var in root.iter("ScalarVariable"):
        kind = next((child.tag for child in var if child.tag in ("Real", "Integer", "Boolean", "String",
                                                                  "Enumeration")), None)
        kind = "Integer" if kind == "Enumeration" else kind    # FMI 2.0: enumerations go through Integer calls
        if kind is not None:
            refs.setdefault(kind, []).append(int(var.get("valueReference")))
    return root.get("guid"), root.find("CoSimulation").get("modelIdentifier"), refs


def install_shim(entries: Dict[str, bytes], warn: Callable[[str], None] = lambda m: print(m, file=sys.stderr)
                 ) -> List[str]:
    """Shim the pythonfmu libraries among an FMU archive's ``entries`` (name -> bytes),
    in place; returns the platforms shimmed. A platform without its compiler keeps
    pythonfmu's library and ``warn`` gets one line saying so."""
    guid, identifier, refs = _identity(entries["modelDescription.xml"])
    done = []
    for platform, (suffix, inner) in INNER.items():
        name = f"binaries/{platform}/{identifier}{suffix}"
        if name not in entries:
            continue
        cc = compiler(platform)
        unshimmed = (f"its {platform} binary is pythonfmu's own, without the GUID check and the other "
                     "guards (on Linux, hosts without Python then need LD_PRELOAD of libpython)")
        if cc is None:
            warn(f"warning: no compiler for the {platform} shim of {identifier} (linux64: gcc on x86-64 Linux; "
                 f"win64: x86_64-w64-mingw32-gcc): {unshimmed}")
            continue
        with tempfile.TemporaryDirectory(prefix="crane_shim_") as tmp:
            target = Path(tmp) / f"{identifier}{suffix}"
            try:
                compile_shim(platform, guid, target, cc, refs)
            except OSError as exc:          # as for the native kernel: a warning, not a failed build
                warn(f"warning: {exc}\n{unshimmed}")
                continue
            inner_name = f"binaries/{platform}/{inner}"
            if inner_name not in entries:      # not shimmed before: move pythonfmu's library aside
                entries[inner_name] = entries[name]
            entries[name] = target.read_bytes()
        done.append(platform)
    return done


def shim_fmu(fmu: Path, **kwargs) -> List[str]:
    """:func:`install_shim` on an ``.fmu`` file (rewritten in place)."""
    fmu = Path(fmu)
    with zipfile.ZipFile(fmu) as zf:
        entries = {info.filename: zf.read(info.filename) for info in zf.infolist()}
    done = install_shim(entries, **kwargs)
    tmp = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(entries):
            zf.writestr(name, entries[name])
    tmp.replace(fmu)
    return done
