"""Choose the implementation of the generated kernels: native (C) or pure Python.

Both are emitted from one symbolic program (``truck_crane.derivation``). The pure
Python module is the reference and the portable fallback.
"""
from __future__ import annotations

import os
import types

from .loggers import LazyLogger

log = LazyLogger(__name__)     # logging: imported at the first message


def load_kernels(backend: str = "auto"):
    """Return a namespace with ``generators, potential, dissipation, cylinder, chassis,
    point_masses`` and ``P_NAMES``.

    Parameters
    ----------
    backend : {"auto", "native", "python"}
        ``auto`` uses the compiled library when one matching this platform and the
        generated source exists and falls back, with a logged notice, to Python; where
        a library is there but unusable, ``native_unusable`` of the namespace says why
        (the FMU logs it as a warning), else it is None.
        The environment variable ``TRUCK_CRANE_BACKEND`` (``native`` or ``python``)
        overrides ``auto``: the way to choose the kernels inside an FMU.
    """
    source = "backend"
    if backend == "auto" and os.environ.get("TRUCK_CRANE_BACKEND"):
        source, backend = "TRUCK_CRANE_BACKEND", os.environ["TRUCK_CRANE_BACKEND"]
    if backend not in ("auto", "native", "python"):
        raise ValueError(f"{source} = {backend!r} is not one of 'auto', 'native', 'python'")
    unusable = None
    if backend in ("auto", "native"):
        try:
            from .native import load_native
            return load_native()
        except (ImportError, OSError) as exc:
            if backend == "native":
                raise
            log.info("native crane kernel not available (%s); using the Python kernel", exc)
            if getattr(exc, "unusable_library", False):       # there, but broken: worth a word
                unusable = f"native crane kernel not usable ({exc}); the Python kernels run instead"
    from .generated import crane_eom
    return types.SimpleNamespace(
        name="python", P_NAMES=crane_eom.P_NAMES, generators=crane_eom.generators,
        potential=crane_eom.potential, dissipation=crane_eom.dissipation,
        cylinder=crane_eom.cylinder, chassis=crane_eom.chassis,
        point_masses=crane_eom.point_masses, native_unusable=unusable)
