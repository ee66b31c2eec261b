"""When a built FMU is stale: the rule of the native kernel, applied to the FMU.

The native kernel's rule (:mod:`truck_crane.native_build`): a build is named by a
hash of the bytes it is built from, never by file times (a checkout, a copy or an
editor's save changes those without changing a byte).  An FMU carries its hashes:

- ``resources/package_digests.txt``: SHA-256 of each bundled package's files, as
  :func:`crane_fmi.builder.package_digests` computes them;
- ``resources/truck_crane/_native/source_hash.txt``: the C sources' hash of the
  kernel it carries (:func:`truck_crane.native_build.source_hash`).

The FMU is stale when one of them differs from the same hash of the source tree.
Build-only files (the builder, its C shim, the slave scripts, which the builder
completes; :data:`crane_fmi.builder.BUILD_ONLY`) leave no copy of themselves in the
FMU: after changing one of them, run ``truck-crane build``.
"""
from __future__ import annotations

import os
import zipfile
from pathlib import Path

__all__ = ["stale_reason", "fmu_is_stale", "tree_package_digest"]

PACKAGES_DIR = Path(__file__).resolve().parents[1]   # fmu_src/ or site-packages/


def _bundled(package: Path, build_only) -> dict:
    """``{"resources/<package>/<file>": bytes}`` of what the builder stages from ``package``
    (its copytree ignore rule: caches, hidden files, build-only paths)."""
    entries = {}
    for directory, dirs, files in os.walk(package):
        rel = Path(directory).relative_to(package.parent).as_posix()
        keep = [n for n in dirs + files if not (n == "__pycache__" or n.endswith(".pyc") or n.startswith(".")
                                                or f"{rel}/{n}" in build_only)]
        dirs[:] = sorted(d for d in dirs if d in keep)
        for name in sorted(f for f in files if f in keep):
            entries[f"resources/{rel}/{name}"] = (Path(directory) / name).read_bytes()
    return entries


def tree_package_digest(name: str) -> str:
    """SHA-256 of package ``name`` of the source tree, as the FMU would carry it."""
    from crane_fmi.builder import BUILD_ONLY, package_digests
    return package_digests(_bundled(PACKAGES_DIR / name, BUILD_ONLY))[name]


def stale_reason(fmu, packages=("truck_crane", "crane_fmi")) -> str | None:
    """Why ``fmu`` must be rebuilt from the tree (``packages``: the bundled project
    packages to compare), or None if it is current."""
    from crane_fmi.builder import PACKAGE_DIGESTS

    fmu = Path(fmu)
    if not fmu.is_file():
        return "missing"
    try:
        with zipfile.ZipFile(fmu) as archive:
            carried = dict(line.split() for line in archive.read(PACKAGE_DIGESTS).decode().splitlines()
                           if line.strip())
            names = set(archive.namelist())
            kernel = "resources/truck_crane/_native/source_hash.txt"
            kernel_hash = archive.read(kernel).decode().strip() if kernel in names else None
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        return f"unreadable ({type(exc).__name__}: {exc})"
    for name in packages:
        if carried.get(name) != tree_package_digest(name):
            return f"its {name} differs from the source tree"
    if "truck_crane" in packages:
        from truck_crane.native_build import c_compiler, source_hash
        # an FMU built without a compiler carries no kernel: current while there is none
        if kernel_hash != source_hash() and (kernel_hash is not None or c_compiler() is not None):
            return "its native kernel was built from other C sources"
    return None


def fmu_is_stale(fmu, **options) -> bool:
    """True if ``fmu`` is missing or :func:`stale_reason` gives a reason."""
    return stale_reason(fmu, **options) is not None
