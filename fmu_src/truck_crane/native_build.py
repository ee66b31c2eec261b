"""Locating and building the native crane library (truck_crane.native loads it).

The library's file name carries the platform and a hash of the C sources and the
compiler flags, ``_native/libcrane_eom-<platform>-<hash>.so``; a library built from
other sources is never loaded. It is built by :func:`build_native` (called from
``build_fmu.py``) or, if missing, on first use when a C compiler exists: into the
package's ``_native`` directory, or into the user cache directory if the package is
read-only (set ``TRUCK_CRANE_NATIVE_BUILD=0`` to never build on first use). Without
library and compiler :func:`load_native` raises ``OSError`` and
``truck_crane.kernels`` falls back to Python. Object files are cached per source in
``_native/.obj`` (hidden: the FMU builder does not bundle them), so changing
``crane_step.c`` does not recompile the large generated kernel.

Numerics: ``-O3`` without ``-ffast-math`` (IEEE semantics, no reassociation, no FMA
contraction: ``-ffp-contract=off``), so the kernels agree with Python to rounding.
On x86-64 GNU/Linux the right-hand side's functions (the generated kernels it calls,
``crane_evaluate``, ``crane_mass_matrix``) are multiversioned (``CRANE_CLONES`` in
``native_src/crane_step.h``): one library, an AVX2 clone chosen at load where the CPU
has AVX2 (about 20 % faster), the x86-64 baseline elsewhere; AVX2 without FMA, so the
clones compute the same bits. The Windows DLL has the baseline only (no ifunc there).

The generated kernels' argument sizes (:func:`kernel_layout`, parsed from the C) are
written beside the library as ``layout-<hash>.json`` when it is built.

Windows hosts: :func:`build_native_win64` cross-compiles the same sources with
mingw-w64 (``x86_64-w64-mingw32-gcc``) into ``libcrane_eom-win_amd64-<hash>.dll``
beside the host's library, the name the loader looks for on 64-bit Windows
(``sysconfig.get_platform()`` is ``win-amd64`` there); libgcc is linked statically,
so the DLL needs only KERNEL32.dll and the C runtime msvcrt.dll.
"""
from __future__ import annotations

import ctypes
import json
import os
import re
import shutil
import subprocess
import sysconfig
import tempfile
import zlib
from pathlib import Path

from .loggers import LazyLogger

log = LazyLogger(__name__)     # logging: imported at the first message

__all__ = ["SOURCES", "STANDALONE_SOURCES", "HEADERS", "CFLAGS", "build_native", "build_native_win64", "c_compiler",
           "mingw_compiler", "library_path",
           "library_name", "source_hash", "load_library", "kernel_layout", "parse_kernel_layout"]

PACKAGE_DIR = Path(__file__).resolve().parent
#: the library's sources, listed (not globbed: native_src also holds C files of other
#: builds, e.g. a standalone FMU's, that this library must not take in)
SOURCES = (PACKAGE_DIR / "generated" / "crane_eom.c",
           *(PACKAGE_DIR / "native_src" / name for name in ("crane_step.c", "crane_mass.c",
                                                            "crane_outputs.c", "crane_checks.c")))
#: the crane without Python (the standalone TruckCrane FMU): the library's sources plus
#: the C start (parameters, model, statics, modal damping, sub-step) and the simulator
STANDALONE_SOURCES = SOURCES + tuple(
    PACKAGE_DIR / "native_src" / name
    for name in ("crane_format.c", "crane_params.c", "crane_build.c", "crane_linalg.c", "crane_powell.c",
                 "crane_statics.c", "crane_damping.c", "crane_substep.c", "crane_sim.c"))
#: every header the sources include (their text is part of the source hash); the two
#: generated ones come from truck_crane/layout.py and signals.py
HEADERS = tuple(PACKAGE_DIR / "native_src" / name
                for name in ("crane_step.h", "crane_layout.h", "crane_output_index.h"))
#: beside the libraries: the hash of the sources they were built from (written with
#: the layout file; read where the sources are not, as inside an FMU)
HASH_FILE = "source_hash.txt"
CFLAGS = ("-O3", "-fPIC", "-shared", "-std=c99", "-ffp-contract=off", "-fno-fast-math")
LIBS = ("-lm",)
#: the win64 cross-compiler (Debian: gcc-mingw-w64-x86-64) and its platform tag
MINGW_CC = "x86_64-w64-mingw32-gcc"
WIN64_TAG = "win_amd64"
_WIN64_FLAGS = ("-static-libgcc",)        # no libgcc_s DLL to ship beside it


def _platform_tag(platform: str | None = None) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", platform or sysconfig.get_platform())


def _suffix(tag: str | None = None) -> str:
    tag = tag or _platform_tag()          # win32, win_amd64, win_arm64, macosx_..., linux_...
    if tag.startswith("win"):
        return ".dll"
    if tag.startswith("macosx"):
        return ".dylib"
    return ".so"


def source_hash() -> str:
    """Hash of the C sources and the compile flags (12 hex digits: CRC-32 and Adler-32
    of them; computed at every load, and zlib is loaded already where hashlib's
    OpenSSL would cost a fresh FMU process a few ms: this tells builds apart, it
    guards against no adversary)."""
    global _last_source_hash
    crc, adler = 0, 1
    try:
        chunks = [b for path in SOURCES + HEADERS for b in (path.name.encode(), path.read_bytes())]
    except OSError:
        # an FMU's extraction folder deleted under a module that a later extraction of
        # the same build reuses (crane_fmi's slaves): the sources this copy loaded
        if _last_source_hash:
            return _last_source_hash
        # an FMU carries the libraries and the hash they were built from, not the C
        # sources (crane_fmi.builder): fewer files for every host to extract
        try:
            _last_source_hash = (PACKAGE_DIR / "_native" / HASH_FILE).read_text().strip()
        except OSError:
            _last_source_hash = ""
        if _last_source_hash:
            return _last_source_hash
        raise
    for chunk in chunks + [" ".join(CFLAGS + LIBS).encode()]:
        crc, adler = zlib.crc32(chunk, crc), zlib.adler32(chunk, adler)
    _last_source_hash = f"{crc:08x}{adler:08x}"[:12]
    return _last_source_hash


_last_source_hash = ""


def library_name(tag: str | None = None) -> str:
    """File name of the library for platform ``tag`` (default: this interpreter's)."""
    tag = tag or _platform_tag()
    return f"libcrane_eom-{tag}-{source_hash()}{_suffix(tag)}"


def _cache_dirs() -> list[Path]:
    """Where a library may live: the package first, then the user cache."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return [PACKAGE_DIR / "_native", Path(base) / "truck_crane"]


def c_compiler() -> str | None:
    """Path of this platform's C compiler (``CC``, else cc, gcc or clang), or None.
    Also used by crane_fmi's FMU build (its C shim)."""
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return shutil.which(cc)
    return None


def mingw_compiler() -> str | None:
    """Path of the win64 cross-compiler (``MINGW_CC`` from the environment, else
    :data:`MINGW_CC`), or None."""
    return shutil.which(os.environ.get("MINGW_CC", MINGW_CC))


def library_path() -> Path | None:
    """The existing library for the current sources, or None."""
    name = library_name()
    for d in _cache_dirs():
        if (d / name).is_file():
            return d / name
    return None


def build_native(dest: str | os.PathLike | None = None, force: bool = False) -> Path:
    """Compile the C sources into the shared library and return its path.

    Parameters
    ----------
    dest : path, optional
        Directory for the library; default the package's ``_native`` directory, or
        the user cache directory if the package directory is not writable.
    force : bool
        Rebuild even if a library for these sources exists.

    Raises
    ------
    OSError
        No C compiler, or compilation failed (the compiler's message is included).
    """
    name = library_name()
    if dest is not None:
        dirs = [Path(dest)]
    else:
        dirs = _cache_dirs()
        if not force:
            existing = library_path()
            if existing is not None:
                _write_layout(existing.parent)
                return existing
    cc = c_compiler()
    if cc is None:
        raise OSError("no C compiler found (set CC or install gcc/clang) to build the native crane kernel")
    return _build_into(dirs, name, cc, _platform_tag(), (), force)


def build_native_win64(dest: str | os.PathLike | None = None, force: bool = False) -> Path:
    """Cross-compile the library for 64-bit Windows with mingw-w64 and return its path.

    Same sources, flags and hash as :func:`build_native`; the DLL goes into ``dest``
    (default: the package's ``_native`` directory, so that the FMU bundles it beside
    the host's library).

    Raises
    ------
    OSError
        mingw-w64 is not installed (``MINGW_CC`` on PATH), or compilation failed.
    """
    cc = mingw_compiler()
    if cc is None:
        raise OSError(f"no {MINGW_CC} found (Debian: apt-get install gcc-mingw-w64-x86-64) "
                      "to cross-compile the native crane kernel for Windows")
    dirs = [Path(dest)] if dest is not None else _cache_dirs()[:1]
    return _build_into(dirs, library_name(WIN64_TAG), cc, WIN64_TAG, _WIN64_FLAGS, force)


def _build_into(dirs, name: str, cc: str, tag: str, extra: tuple, force: bool) -> Path:
    last_error = None
    suffix = _suffix(tag)
    for d in dirs:
        target = d / name
        if target.is_file() and not force:
            _write_layout(d)
            return target
        try:
            d.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=suffix, dir=d)
            os.close(fd)
        except OSError as exc:
            last_error = exc
            continue
        try:
            objects = [_compile_object(cc, src, d / ".obj", tag) for src in SOURCES]   # hidden: not bundled
            _run([cc, *_flags(tag), *extra, *map(str, objects), "-o", tmp, *LIBS])
            os.replace(tmp, target)          # atomic: concurrent builders never see half a file
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        log.info("built native crane kernel %s", target)
        _remove_stale(d, name, tag)
        _write_layout(d)
        return target
    raise OSError(f"no writable directory for the native crane kernel ({last_error})")


def _flags(tag: str) -> tuple:
    # -fPIC means nothing for a Windows DLL (mingw warns about it)
    return tuple(f for f in CFLAGS if f != "-fPIC") if tag.startswith("win") else CFLAGS


# ---- kernel metadata from the generated source --------------------------------------
#: a kernel's signature in the generated C (compiled where used: not on an FMU's start-up)
_SIG = r"^void crane_(\w+)\(([^)]*)\)\s*$"


def parse_kernel_layout(src: str) -> tuple[list[str], dict[str, list[tuple[str, int]]]]:
    """P_NAMES and, per kernel, its outputs with their flat sizes, read from the C.

    The emitter writes ``memset(out, 0, size ...)`` when an output has zero entries
    and otherwise assigns every index, so the size is the memset size or the largest
    index + 1.
    """
    layout = {}
    m = re.search(r"^/\* p = \[(.*)\] \(P_NAMES\) \*/$", src, re.M)
    p_names = [n.strip() for n in m.group(1).split(",")] if m else None
    bodies = re.split(_SIG, src, flags=re.M)[1:]
    for name, args, body in zip(bodies[0::3], bodies[1::3], bodies[2::3]):
        body = body.split("\n}\n", 1)[0]
        outs = [a.split("*")[1].strip() for a in args.split(",") if not a.strip().startswith("const")]
        sizes = []
        for o in outs:
            m = re.search(rf"memset\({o}, 0, (\d+) \* sizeof\(double\)\)", body)
            if m:
                sizes.append((o, int(m.group(1))))
            else:
                idx = [int(k) for k in re.findall(rf"^\s+{o}\[(\d+)\] = ", body, re.M)]
                sizes.append((o, max(idx) + 1))
        layout[name] = sizes
        if m is None and (p_names is None or name == "generators"):   # sources before P_NAMES was written
            found = re.findall(r"const double (\w+) = p\[(\d+)\];", body)
            if found:
                p_names = [n for n, i in sorted(found, key=lambda t: int(t[1]))]
    return p_names, layout


def _layout_file(directory: Path) -> Path:
    return directory / f"layout-{source_hash()}.json"


def kernel_layout() -> tuple[list[str], dict[str, list[tuple[str, int]]]]:
    """:func:`parse_kernel_layout` of the generated C, read from ``layout-<hash>.json``
    beside the library where the build wrote it (parsing the 130 kB source with some
    20 regular expressions costs a fresh process about 5 ms at start-up)."""
    for d in _cache_dirs():
        try:
            p_names, layout = json.loads(_layout_file(d).read_text())
            return p_names, {k: [tuple(e) for e in v] for k, v in layout.items()}
        except (OSError, ValueError, TypeError):
            continue
    return parse_kernel_layout(SOURCES[0].read_text())


def _write_layout(directory: Path) -> None:
    recorded = directory / HASH_FILE
    if not recorded.is_file() or recorded.read_text().strip() != source_hash():
        fd, tmp = tempfile.mkstemp(prefix=".hash-", suffix=".txt", dir=directory)
        with os.fdopen(fd, "w") as f:
            f.write(source_hash() + "\n")
        os.replace(tmp, recorded)
    target = _layout_file(directory)
    if target.is_file():
        return
    fd, tmp = tempfile.mkstemp(prefix=".layout-", suffix=".json", dir=directory)
    with os.fdopen(fd, "w") as f:
        json.dump(parse_kernel_layout(SOURCES[0].read_text()), f)
    os.replace(tmp, target)
    for old in directory.glob("layout-*.json"):
        if old != target:
            old.unlink(missing_ok=True)


def _run(cmd: list[str]) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise OSError(f"compiling the native crane kernel failed:\n{' '.join(cmd)}\n{res.stderr}")


def _compile_object(cc: str, src: Path, obj_dir: Path, tag: str) -> Path:
    """Object file of one source, cached by a hash of that source, the headers and the
    flags (the generated kernel takes most of the compile time and changes rarely)."""
    import hashlib                 # build time only
    h = hashlib.sha256(src.read_bytes())
    for path in HEADERS:
        h.update(path.read_bytes())
    h.update(" ".join(_flags(tag)).encode())
    obj = obj_dir / f"{src.stem}-{tag}-{h.hexdigest()[:12]}.o"
    if not obj.is_file():
        obj_dir.mkdir(parents=True, exist_ok=True)
        for old in obj_dir.glob(f"{src.stem}-{tag}-*.o"):
            old.unlink(missing_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".o", dir=obj_dir)
        os.close(fd)
        try:
            _run([cc, *[f for f in _flags(tag) if f != "-shared"], "-I", str(HEADERS[0].parent),
                  "-c", str(src), "-o", tmp])
            os.replace(tmp, obj)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return obj


def _remove_stale(d: Path, keep: str, tag: str) -> None:
    """Delete libraries of platform ``tag`` built from other sources."""
    for old in d.glob(f"libcrane_eom-{tag}-*{_suffix(tag)}"):
        if old.name != keep:
            try:
                old.unlink()
            except OSError:
                pass


def load_library() -> ctypes.CDLL:
    path = library_path()
    if path is None:
        if os.environ.get("TRUCK_CRANE_NATIVE_BUILD", "1") == "0":
            raise OSError(f"no {library_name()} and building on first use is disabled "
                          "(TRUCK_CRANE_NATIVE_BUILD=0)")
        if not SOURCES[0].is_file():
            raise OSError(f"no {library_name()} and no C sources to build it from (an FMU "
                          "carries the libraries of its platforms only)")
        log.warning("building the native crane kernel for this platform (about a minute, once)")
        path = build_native()
    elif SOURCES[0].is_file():
        try:    # a library built before the hash file existed: record it for the FMUs
            _write_layout(path.parent)
        except OSError:
            pass
    return ctypes.CDLL(str(path))
