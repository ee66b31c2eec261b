"""Optional system tools in tests: skip with the reason where one is missing, fail on CI.

Some tests need a program the Python install does not bring: ffmpeg, a C compiler,
mingw-w64, wine, valgrind, cmake.  On a developer's machine without it such a test
skips and says which tool is missing and which Debian package brings it.  On CI
(environment variable ``CI`` set to ``true``, as GitHub Actions, GitLab CI and most
others set it) the same test fails instead: CI installs every tool (``.ci/run``), so a
missing one there means the proof the test gives was not made.

Every test that looks for a tool goes through :func:`need_tool`, :func:`need` or
:func:`need_module` (``tests/test_tools.py`` checks that no other test does it itself).
"""
from __future__ import annotations

import importlib
import os
import shutil

import pytest

__all__ = ["on_ci", "missing", "need", "need_tool", "need_module", "c_compiler", "mingw_compiler", "wine"]

#: program -> Debian package that installs it
PACKAGES = {
    "ffmpeg": "ffmpeg", "ffprobe": "ffmpeg",
    "valgrind": "valgrind",
    "gcc": "build-essential", "cc": "build-essential",
    "x86_64-w64-mingw32-gcc": "gcc-mingw-w64-x86-64", "x86_64-w64-mingw32-objdump": "binutils-mingw-w64-x86-64",
    "wine64": "wine64", "wine": "wine64",
    "cmake": "cmake",
}


def on_ci() -> bool:
    """True where the environment says this is a CI run (``CI`` = true, 1 or yes)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes", "on")


def missing(reason: str):
    """End the running test: skipped with ``reason``, or failed with it on CI."""
    if on_ci():
        pytest.fail(f"{reason} (CI=true: CI must install it)", pytrace=False)
    pytest.skip(reason)


def need(value, reason: str):
    """``value`` if it is true (a path, a compiler, ...), else :func:`missing` with ``reason``."""
    if not value:
        missing(reason)
    return value


def _found(name: str) -> str | None:
    if os.path.isabs(name):
        return name if os.access(name, os.X_OK) else None
    return shutil.which(name)


def need_tool(*names: str, why: str = "") -> str:
    """Path of the first of the programs ``names`` that is installed (on PATH, or an
    absolute path that is executable); otherwise :func:`missing` naming the first one,
    its Debian package and ``why`` the test needs it."""
    for name in names:
        path = _found(name)
        if path:
            return path
    package = PACKAGES.get(os.path.basename(names[0]))
    return missing(f"{names[0]} is not installed" + (f" (Debian: {package})" if package else "")
                   + (f": {why}" if why else ""))


def need_module(name: str, why: str = ""):
    """The imported module ``name``, or :func:`missing` (an engine wheel that does not
    install on this platform)."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        return missing(f"Python module {name} cannot be imported ({exc})" + (f": {why}" if why else ""))


def c_compiler(why: str = "") -> str:
    """This platform's C compiler, as the project's builds find it."""
    from truck_crane.native_build import c_compiler as find
    return need(find(), "no C compiler (cc, gcc or clang; Debian: build-essential)" + (f": {why}" if why else ""))


def mingw_compiler(why: str = "") -> str:
    """The win64 cross-compiler, as the project's builds find it (``MINGW_CC``)."""
    from truck_crane.native_build import MINGW_CC, mingw_compiler as find
    return need(find(), f"{MINGW_CC} is not installed (Debian: gcc-mingw-w64-x86-64)" + (f": {why}" if why else ""))


def wine(why: str = "") -> str:
    """wine for 64-bit programs: on PATH, or where Debian's wine64 package puts it."""
    return need_tool("wine64", "wine", "/usr/lib/wine/wine64", why=why)
