"""The committed generated code is exactly what the derivation produces now."""
import time

import pytest

from truck_crane.derivation.build import GENERATED_DIR, generate


@pytest.mark.slow
def test_regeneration_reproduces_committed_sources():
    t0 = time.perf_counter()
    py, c = generate()
    elapsed = time.perf_counter() - t0
    assert py == (GENERATED_DIR / "crane_eom.py").read_text(), "run: python -m truck_crane.derivation"
    assert c == (GENERATED_DIR / "crane_eom.c").read_text(), "run: python -m truck_crane.derivation"
    print(f"derivation time {elapsed:.1f} s")
