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
"""
from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

log = logging.getLogger(__name__)

__all__ = ["SOURCES", "HEADERS", "CFLAGS", "build_native", "library_path", "library_name",
           "source_hash", "load_library"]

PACKAGE_DIR = Path(__file__).resolve().parent
SOURCES = (PACKAGE_DIR / "generated" / "crane_eom.c", PACKAGE_DIR / "native_src" / "crane_step.c",
           PACKAGE_DIR / "native_src" / "crane_mass.c", PACKAGE_DIR / "native_src" / "crane_outputs.c")
HEADERS = (PACKAGE_DIR / "native_src" / "crane_step.h",)
CFLAGS = ("-O3", "-fPIC", "-shared", "-std=c99", "-ffp-contract=off", "-fno-fast-math")
LIBS = ("-lm",)



def _platform_tag() -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", sysconfig.get_platform())


def _suffix() -> str:
    if sys.platform == "win32":
        return ".dll"
    if sys.platform == "darwin":
        return ".dylib"
    return ".so"


def source_hash() -> str:
    """Hash of the C sources and the compile flags (12 hex digits)."""
    h = hashlib.sha256()
    for path in SOURCES + HEADERS:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    h.update(" ".join(CFLAGS + LIBS).encode())
    return h.hexdigest()[:12]


def library_name() -> str:
    return f"libcrane_eom-{_platform_tag()}-{source_hash()}{_suffix()}"


def _cache_dirs() -> list[Path]:
    """Where a library may live: the package first, then the user cache."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return [PACKAGE_DIR / "_native", Path(base) / "truck_crane"]


def _compiler() -> str | None:
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return shutil.which(cc)
    return None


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
                return existing
    cc = _compiler()
    if cc is None:
        raise OSError("no C compiler found (set CC or install gcc/clang) to build the native crane kernel")
    last_error = None
    for d in dirs:
        target = d / name
        if target.is_file() and not force:
            return target
        try:
            d.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=_suffix(), dir=d)
            os.close(fd)
        except OSError as exc:
            last_error = exc
            continue
        try:
            objects = [_compile_object(cc, src, d / ".obj") for src in SOURCES]   # hidden: not bundled
            _run([cc, *CFLAGS, *map(str, objects), "-o", tmp, *LIBS])
            os.replace(tmp, target)          # atomic: concurrent builders never see half a file
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        log.info("built native crane kernel %s", target)
        _remove_stale(d, name)
        return target
    raise OSError(f"no writable directory for the native crane kernel ({last_error})")


def _run(cmd: list[str]) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise OSError(f"compiling the native crane kernel failed:\n{' '.join(cmd)}\n{res.stderr}")


def _compile_object(cc: str, src: Path, obj_dir: Path) -> Path:
    """Object file of one source, cached by a hash of that source, the headers and the
    flags (the generated kernel takes most of the compile time and changes rarely)."""
    h = hashlib.sha256(src.read_bytes())
    for path in HEADERS:
        h.update(path.read_bytes())
    h.update(" ".join(CFLAGS).encode())
    obj = obj_dir / f"{src.stem}-{_platform_tag()}-{h.hexdigest()[:12]}.o"
    if not obj.is_file():
        obj_dir.mkdir(parents=True, exist_ok=True)
        for old in obj_dir.glob(f"{src.stem}-{_platform_tag()}-*.o"):
            old.unlink(missing_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".o", dir=obj_dir)
        os.close(fd)
        try:
            _run([cc, *[f for f in CFLAGS if f != "-shared"], "-I", str(HEADERS[0].parent),
                  "-c", str(src), "-o", tmp])
            os.replace(tmp, obj)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return obj


def _remove_stale(d: Path, keep: str) -> None:
    """Delete libraries of this platform built from other sources."""
    for old in d.glob(f"libcrane_eom-{_platform_tag()}-*{_suffix()}"):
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
        log.warning("building the native crane kernel for this platform (about a minute, once)")
        path = build_native()
    return ctypes.CDLL(str(path))
