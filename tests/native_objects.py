"""The crane in C (native_build.STANDALONE_SOURCES) compiled once per test session into
one shared library, for the tests that call the C through ctypes or link a driver
against it (test_native_start, test_native_sim, test_native_build_model).

One set of flags for all: -O2 without contraction or fast math (the results are
compared with Python's to the bit or near it), warnings as errors for every file, the
generated kernels allowed their unused locals (sympy declares every input). A marker
file says the build is complete (a session fixture imported into several modules runs
once per module), a lock file that one process of the session builds it.
"""
from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

from project_build import once, session_base
from tools import need_tool
from truck_crane import native_build

NATIVE_SRC = native_build.PACKAGE_DIR / "native_src"
FLAGS = ["-O2", "-std=c99", "-fPIC", "-ffp-contract=off", "-fno-fast-math"]
STRICT = ["-Wall", "-Wextra", "-Werror"]
GENERATED_RELAXED = ["-Wno-unused-variable", "-Wno-unused-parameter"]


@dataclass(frozen=True)
class NativeLibrary:
    cc: str
    folder: Path
    objects: tuple        # of Path, in STANDALONE_SOURCES order
    lib: Path             # the shared library of all of them


def native_library(base: Path) -> NativeLibrary:
    cc = need_tool("gcc", "cc", why="builds the crane's C under test")
    shared = session_base(base)
    folder = shared / "native_objects"
    objects = tuple(folder / (src.stem + ".o") for src in native_build.STANDALONE_SOURCES)
    lib = folder / "libcrane_native_test.so"
    with once(shared, "native_objects"):
        if not (folder / "ok").is_file():
            folder.mkdir(parents=True, exist_ok=True)
            for src, obj in zip(native_build.STANDALONE_SOURCES, objects):
                extra = [] if src.parent == NATIVE_SRC else GENERATED_RELAXED
                subprocess.run([cc, *FLAGS, *STRICT, *extra, "-I", str(NATIVE_SRC), "-c", str(src), "-o", str(obj)],
                               check=True)
            subprocess.run([cc, "-shared", "-Wl,--no-undefined", "-o", str(lib), *map(str, objects), "-lm"],
                           check=True)
            (folder / "ok").write_text("")
    return NativeLibrary(cc, folder, objects, lib)
