"""The committed generated code is exactly what the generators produce now."""
import time

import pytest

from truck_crane import layout
from truck_crane.derivation import layout_headers
from truck_crane.derivation.build import GENERATED_DIR, generate


@pytest.mark.slow
def test_regeneration_reproduces_committed_sources():
    t0 = time.perf_counter()
    py, c = generate()
    elapsed = time.perf_counter() - t0
    assert py == (GENERATED_DIR / "crane_eom.py").read_text(), "run: python -m truck_crane.derivation"
    assert c == (GENERATED_DIR / "crane_eom.c").read_text(), "run: python -m truck_crane.derivation"
    print(f"derivation time {elapsed:.1f} s")


def test_layout_files_are_generated_from_the_description():
    stale = layout_headers.stale()
    assert not stale, f"stale: {[str(p) for p in stale]}; run: {layout_headers.COMMAND}"


def test_a_changed_description_makes_the_layout_files_stale(monkeypatch):
    entries = list(layout.CRANE_MODEL)
    i = next(k for k, e in enumerate(entries) if getattr(e, "name", None) == "k_sup")
    entries[i], entries[i + 1] = entries[i + 1], entries[i]           # k_sup <-> c_sup
    monkeypatch.setattr(layout, "STRUCTS", {**layout.STRUCTS, "crane_model": tuple(entries)})
    assert layout_headers.stale() == [layout_headers.LAYOUT_H]
    monkeypatch.undo()
    assert layout_headers.stale() == []
    monkeypatch.setattr(layout, "STEP_TIME_TOLERANCE", 1e-8)
    assert set(layout_headers.stale()) == {layout_headers.LAYOUT_H, layout_headers.SLAVE_BASE}
