"""The crane without Python (native_build.STANDALONE_SOURCES) as a shared library for
tests: the C simulator (crane_sim.c) driven from ctypes, beside the Python one."""
from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import numpy as np

from truck_crane import native_build
from truck_crane.parameters import PARAMETERS

NATIVE_SRC = native_build.PACKAGE_DIR / "native_src"
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror")
N_STATE = 3 + 2 * 40 + 14


def build(directory: Path, extra=(), name="libcrane_sim.so") -> Path:
    """Compile every standalone source (warnings as errors, but for the generated
    kernels, whose unused locals are sympy's) into directory/name."""
    objects = []
    for src in native_build.STANDALONE_SOURCES:
        obj = directory / (src.stem + ".o")
        warn = STRICT if src.parent == NATIVE_SRC else ("-std=c99",)
        subprocess.run(["gcc", "-O2", "-fPIC", "-ffp-contract=off", *warn, *extra, "-I", str(NATIVE_SRC),
                        "-c", str(src), "-o", str(obj)], check=True)
        objects.append(str(obj))
    lib = directory / name
    subprocess.run(["gcc", "-shared", "-Wl,--no-undefined", *extra, "-o", str(lib), *objects, "-lm"], check=True)
    return lib


class CSim:
    """crane_sim.h through ctypes: the C simulator of one parameter set."""

    def __init__(self, lib_path: Path, parameters: dict | None = None):
        lib = self.lib = ctypes.CDLL(str(lib_path))
        vp, dp, cp, sz = ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_char_p, ctypes.c_size_t
        lib.crane_sim_new.restype = vp
        lib.crane_sim_new.argtypes = [dp, cp, sz]
        lib.crane_sim_initialize.argtypes = [vp, ctypes.c_double, cp, sz, cp, sz]
        lib.crane_sim_set_inputs.argtypes = [vp, dp]
        lib.crane_sim_step.argtypes = [vp, ctypes.c_double, cp, sz]
        lib.crane_sim_outputs.restype = dp
        lib.crane_sim_outputs.argtypes = [vp, ctypes.POINTER(ctypes.c_int)]
        lib.crane_sim_get_state.argtypes = [vp, dp]
        lib.crane_sim_set_state.argtypes = [vp, dp, sz, cp, sz]
        lib.crane_sim_free.argtypes = [vp]
        values = {n: float(p.value) for n, p in PARAMETERS.items()}
        values.update({k: float(v) for k, v in (parameters or {}).items()})
        self.par = np.array([values[n] for n in PARAMETERS], dtype=float)
        self._msg = ctypes.create_string_buffer(512)
        self._warn = ctypes.create_string_buffer(512)
        self.ptr = lib.crane_sim_new(self._p(self.par), self._msg, 512)
        self.error = "" if self.ptr else self._msg.value.decode()

    @staticmethod
    def _p(a: np.ndarray):
        return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def initialize(self, t0=0.0) -> str:
        """'' or the error message; self.warning: the sub-step warning."""
        r = self.lib.crane_sim_initialize(self.ptr, t0, self._msg, 512, self._warn, 512)
        self.warning = self._warn.value.decode()
        return self._msg.value.decode() if r else ""

    def set_inputs(self, u) -> None:
        u = np.ascontiguousarray(u, dtype=float)
        self.lib.crane_sim_set_inputs(self.ptr, self._p(u))

    def step(self, h: float) -> str:
        return self._msg.value.decode() if self.lib.crane_sim_step(self.ptr, h, self._msg, 512) else ""

    def outputs(self) -> tuple[np.ndarray, bool]:
        finite = ctypes.c_int()
        o = self.lib.crane_sim_outputs(self.ptr, ctypes.byref(finite))
        return np.ctypeslib.as_array(o, shape=(79,)).copy(), bool(finite.value)

    def state(self) -> np.ndarray:
        v = np.empty(N_STATE)
        self.lib.crane_sim_get_state(self.ptr, self._p(v))
        return v

    def set_state(self, v) -> str:
        v = np.ascontiguousarray(v, dtype=float)
        r = self.lib.crane_sim_set_state(self.ptr, self._p(v), v.size, self._msg, 512)
        return self._msg.value.decode() if r else ""

    def close(self) -> None:
        if self.ptr:
            self.lib.crane_sim_free(self.ptr)
            self.ptr = None
