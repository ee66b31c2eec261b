"""The serialized FMU state: a versioned binary record that is parsed, never unpickled.

Layout (little endian)::

    magic     8 bytes   b"CRANEFMU"
    version   uint16    FORMAT_VERSION
    flags     uint16    bit 0 initialized, bit 1 failed, bit 2 terminated
    identity 16 bytes   fingerprint of the FMU class and its variable table
    time      float64   communication time of the state
    n_values  uint32    number of variable values (= table length)
    n_model   uint32    number of model-state numbers
    values    n_values float64
    model     n_model float64
    crc32     uint32    of everything before it

A state from another FMU (or another version of this one), a truncated or
altered one is refused with a :class:`StateError` naming what is wrong; no byte
of it is ever executed.
"""
from __future__ import annotations

import struct
import zlib
from typing import NamedTuple

import numpy as np

MAGIC = b"CRANEFMU"
FORMAT_VERSION = 1
HEADER = struct.Struct("<8sHH16sdII")
CRC = struct.Struct("<I")
INITIALIZED, FAILED, TERMINATED = 1, 2, 4
#: no real state of these FMUs comes near this; a bound keeps a crafted header harmless
MAX_NUMBERS = 1 << 20


class StateError(ValueError):
    """A serialized state that this FMU cannot restore."""


class FmuState(NamedTuple):
    time: float
    flags: int
    values: np.ndarray
    model: np.ndarray


def fingerprint(class_name: str, table) -> bytes:
    """16 bytes identifying an FMU class and its variable table (names, types, causality)."""
    import hashlib   # here: OpenSSL's import costs a fresh FMU process 2-3 ms at start-up
    text = "\n".join([class_name] + [f"{v.name}:{v.type}:{v.causality}" for v in table])
    return hashlib.sha256(text.encode()).digest()[:16]


def encode(identity: bytes, state: FmuState) -> bytes:
    values = np.ascontiguousarray(state.values, dtype="<f8")
    model = np.ascontiguousarray(state.model, dtype="<f8").ravel()
    body = HEADER.pack(MAGIC, FORMAT_VERSION, state.flags, identity, float(state.time),
                       values.size, model.size) + values.tobytes() + model.tobytes()
    return body + CRC.pack(zlib.crc32(body))


def decode(blob, identity: bytes, n_values: int) -> FmuState:
    """Parse ``blob``; raises :class:`StateError` unless it is a whole, unaltered state of
    the FMU with ``identity`` and ``n_values`` variables."""
    if not isinstance(blob, (bytes, bytearray, memoryview)):
        raise StateError(f"expected bytes, got {type(blob).__name__}")
    blob = bytes(blob)
    if len(blob) < HEADER.size + CRC.size:
        raise StateError(f"{len(blob)} bytes, shorter than the {HEADER.size + CRC.size}-byte "
                         "header of a serialized state")
    magic, version, flags, ident, time, n_val, n_model = HEADER.unpack_from(blob)
    if magic != MAGIC:
        raise StateError(f"not a serialized state of this FMU (starts with {blob[:8]!r})")
    if version != FORMAT_VERSION:
        raise StateError(f"state format version {version}, this FMU reads version {FORMAT_VERSION}")
    if ident != identity:
        raise StateError("state of another FMU (its identity does not match this FMU's variables)")
    if n_val != n_values or n_model > MAX_NUMBERS:
        raise StateError(f"state holds {n_val} values and {n_model} model numbers; "
                         f"this FMU has {n_values} values")
    expected = HEADER.size + 8 * (n_val + n_model) + CRC.size
    if len(blob) != expected:
        raise StateError(f"state is {len(blob)} bytes, its header says {expected} (truncated or padded)")
    (crc,) = CRC.unpack_from(blob, expected - CRC.size)
    if crc != zlib.crc32(blob[:expected - CRC.size]):
        raise StateError("state checksum does not match (altered bytes)")
    if flags & ~(INITIALIZED | FAILED | TERMINATED):
        raise StateError(f"unknown state flags {flags:#x}")
    numbers = np.frombuffer(blob, dtype="<f8", count=n_val + n_model, offset=HEADER.size).astype(float)
    if not np.isfinite(time):
        raise StateError(f"state time {time!r} is not finite")
    return FmuState(time, flags, numbers[:n_val], numbers[n_val:])
