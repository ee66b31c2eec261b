"""crane_format.c's crane_repr against Python's own repr(float): C messages quote
numbers as the Python model's messages do."""
import ctypes
import random
import struct
import subprocess
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "fmu_src" / "truck_crane" / "native_src" / "crane_format.c"


@pytest.fixture(scope="module")
def crane_repr(tmp_path_factory):
    lib_path = tmp_path_factory.mktemp("fmt") / "libfmt.so"
    subprocess.run(["gcc", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared",
                    "-o", str(lib_path), str(SRC), "-lm"], check=True)
    lib = ctypes.CDLL(str(lib_path))
    lib.crane_repr.restype = ctypes.c_char_p
    lib.crane_repr.argtypes = [ctypes.c_double, ctypes.c_char_p, ctypes.c_size_t]
    buf = ctypes.create_string_buffer(32)
    return lambda x: lib.crane_repr(x, buf, 32).decode()


def test_repr_of_special_and_boundary_values(crane_repr):
    values = [0.0, -0.0, 1.0, 3.0, 0.5, 0.1, 1 / 3, 1e-5, 1e-4, 0.0001234, 1e15, 1e16,
              9999999999999998.0, 123456789012345.6, 1.5e300, 5e-324, -2.5, 2.0 ** 60, 1e22,
              float("nan"), float("inf"), float("-inf")]
    assert [crane_repr(v) for v in values] == [repr(v) for v in values]


def test_repr_of_random_doubles(crane_repr):
    rng = random.Random(7)
    values = [struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0] for _ in range(20000)]
    values += [round(rng.uniform(-1e4, 1e4), rng.randint(0, 6)) for _ in range(20000)]
    bad = [(repr(v), crane_repr(v)) for v in values if crane_repr(v) != repr(v)]
    assert not bad, bad[:5]


def test_truncates_into_a_short_buffer(tmp_path):
    # a buffer shorter than the text gets a NUL-terminated prefix, nothing written beyond it
    lib_path = tmp_path / "libfmt.so"
    subprocess.run(["gcc", "-O2", "-std=c99", "-fPIC", "-shared", "-o", str(lib_path), str(SRC), "-lm"],
                   check=True)
    lib = ctypes.CDLL(str(lib_path))
    lib.crane_repr.argtypes = [ctypes.c_double, ctypes.c_char_p, ctypes.c_size_t]
    buf = ctypes.create_string_buffer(b"\xff" * 8)
    lib.crane_repr(1.2345678, buf, 4)
    assert buf.raw[:4] == b"1.2\0" and buf.raw[4:8] == b"\xff" * 4
