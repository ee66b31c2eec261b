"""Native (C) kernels against the pure-Python reference kernels.

Both are printed from one CSE program (``truck_crane.derivation``), so they must agree
to rounding at any state, and a simulation must not notice which one it runs on.
"""
from __future__ import annotations

import logging

import numpy as np
import pytest

from truck_crane import native, native_build
from truck_crane.generated import crane_eom as py
from truck_crane.kernels import load_kernels
from truck_crane.model import CraneModel
from truck_crane.simulator import CraneSimulator

RTOL_KERNEL = 1e-12
RTOL_SIM = 1e-9


@pytest.fixture(scope="module")
def nat():
    return load_native_or_fail()


def load_native_or_fail():
    ns = native.load_native()
    assert ns.name == "native"
    return ns


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.normal(scale=0.02, size=18)
        q[9:11] = rng.normal(scale=0.3, size=2)
        q[11] = rng.uniform(-np.pi, np.pi)
        q[12] = rng.uniform(0.1, 1.4)
        q[13] = rng.uniform(0.5, 30.0)
        q[15] = rng.uniform(8.0, 18.0)
        q[16:18] = rng.normal(scale=2.0, size=2)
        qd = rng.normal(scale=0.3, size=18)
        yield q, qd


def rel_diff(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    scale = max(float(np.max(np.abs(b))), 1e-300)
    return float(np.max(np.abs(a - b))) / scale


def test_layout_matches_python_module(nat):
    assert nat.P_NAMES == py.P_NAMES
    assert nat.N_GEN == py.N_GEN


@pytest.mark.parametrize("name", native.KERNEL_NAMES)
def test_kernels_agree_with_python(nat, name):
    p = CraneModel(backend="python").p
    for q, qd in random_states(25):
        args = {"generators": (q, qd, p), "potential": (q, p), "dissipation": (q, qd, p),
                "cylinder": (q, p), "chassis": (q, p), "point_masses": (p,)}[name]
        a, b = getattr(nat, name)(*args), getattr(py, name)(*args)
        if not isinstance(b, tuple):
            a, b = (a,), (b,)
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert np.shape(x) == np.shape(y)
            assert type(x) is type(y) or isinstance(x, np.ndarray)
            assert rel_diff(x, y) <= RTOL_KERNEL, name


def test_outputs_are_fresh_arrays(nat):
    p = CraneModel(backend="python").p
    (q1, qd1), (q2, qd2) = random_states(2, seed=3)
    r1, _, _ = nat.generators(q1, qd1, p)
    keep = r1.copy()
    nat.generators(q2, qd2, p)
    np.testing.assert_array_equal(r1, keep)


def test_wrong_input_size_is_an_error(nat):
    p = CraneModel(backend="python").p
    with pytest.raises(ValueError):
        nat.potential(np.zeros(17), p)


def test_load_kernels_native_backend():
    assert load_kernels("native").name == "native"
    assert load_kernels("python").name == "python"


def test_library_name_carries_source_hash():
    path = native_build.library_path()
    assert path is not None and native_build.source_hash() in path.name
    assert native_build.build_native() == path          # up to date: no rebuild


def test_build_into_other_directory(tmp_path, monkeypatch):
    # a changed C source gets a new name, so a stale library is never picked up
    name = native_build.library_name()
    monkeypatch.setattr(native_build, "CFLAGS", native_build.CFLAGS + ("-DCRANE_TEST_ONLY",))
    assert native_build.library_name() != name
    monkeypatch.setattr(native_build, "SOURCES", (native_build.SOURCES[1],))   # small source, quick build
    path = native_build.build_native(tmp_path)
    assert path.parent == tmp_path and path.is_file()


def run(backend, t_end=3.0, h=0.01, C_modal=None):
    sim = CraneSimulator({"hoist.mode": 2}, backend=backend)
    sim.initialize()
    if C_modal is not None:
        sim.model.C_modal[...] = C_modal    # the native stepper reads this array
    rows = [sim.outputs().copy()]
    sim.set_input("hoist.speed_cmd", 0.25)
    for _ in range(round(t_end / h)):
        sim.step(h)
        rows.append(sim.outputs().copy())
    return np.array(rows)


@pytest.mark.slow
def test_hoisting_run_same_on_both_backends():
    # the structural damping matrix comes from a finite-difference linearization, which
    # the two kernels give alike to about 1e-10 (test below); here both integrate with
    # the same one, so only the stepping is compared
    sim = CraneSimulator({"hoist.mode": 2}, backend="python")
    sim.initialize()
    a, b = run("native", C_modal=sim.model.C_modal), run("python")
    scale = np.maximum(np.max(np.abs(b), axis=0), 1e-12)
    err = np.max(np.abs(a - b), axis=0) / scale
    assert np.max(err) <= RTOL_SIM, np.argmax(err)


def test_auto_falls_back_to_python_without_library(monkeypatch, caplog):
    monkeypatch.setattr(native, "_cache", {})
    monkeypatch.setattr(native_build, "library_path", lambda: None)
    monkeypatch.setenv("TRUCK_CRANE_NATIVE_BUILD", "0")
    caplog.set_level(logging.INFO, logger="truck_crane.kernels")
    assert load_kernels("auto").name == "python"
    assert "native crane kernel not available" in caplog.text
    with pytest.raises(OSError, match="TRUCK_CRANE_NATIVE_BUILD"):
        load_kernels("native")


def test_structural_damping_matrix_same_on_both_backends():
    Cs = []
    for backend in ("native", "python"):
        sim = CraneSimulator({"hoist.mode": 2}, backend=backend)
        sim.initialize()
        Cs.append(sim.model.C_modal.copy())
    assert np.abs(Cs[0]).max() > 0
    assert np.abs(Cs[0] - Cs[1]).max() <= 1e-9 * np.abs(Cs[1]).max()
