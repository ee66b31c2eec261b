"""Build a project FMU with pythonfmu and complete its model description.

:func:`build_fmu` runs :class:`pythonfmu.FmuBuilder`, bundling the project
packages as resources and adding ``resources/requirements.txt``, then rewrites
``modelDescription.xml`` inside the archive with
:func:`crane_fmi.model_description.complete_model_description` and puts the C
shim of :mod:`crane_fmi.shim_build` in front of pythonfmu's binaries. What it does
because of how pythonfmu 0.7.0 behaves (the slave bootstrap, a module name per build,
FmuBuilder without side effects, the version check) is :mod:`crane_fmi.pythonfmu_compat`'s.
"""
from __future__ import annotations

import hashlib
import importlib.util
import inspect
import py_compile
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Iterable, Optional, Sequence, Union

from pythonfmu.fmi2slave import Fmi2Slave

from . import pythonfmu_compat as compat
from .model_description import complete_model_description
from .shim_build import install_shim

PathLike = Union[str, Path]
FMU_SRC = Path(__file__).resolve().parent.parent
#: Packages every project FMU carries in ``resources/``.
DEFAULT_PROJECT_PACKAGES = (FMU_SRC / "crane_fmi", FMU_SRC / "crane_parts")


def load_slave_class(slave_script: PathLike) -> type:
    """Import ``slave_script`` and return its (unique, most derived) ``Fmi2Slave`` class."""
    script = Path(slave_script).resolve()
    module_name = script.stem
    module = sys.modules.get(module_name)
    if module is None or Path(getattr(module, "__file__", "")).resolve() != script:
        spec = importlib.util.spec_from_file_location(module_name, script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    classes = [c for _, c in inspect.getmembers(module, inspect.isclass)
               if issubclass(c, Fmi2Slave) and not inspect.isabstract(c)
               and c.__module__ == module.__name__]
    if len(classes) != 1:
        raise ValueError(f"{script}: expected exactly one Fmi2Slave class, found {classes}")
    return classes[0]


#: Parts of the project packages that only build FMUs, kernels or docs (and import
#: build-time dependencies: sympy, lxml, pythonfmu's builder): never run inside an FMU,
#: so not bundled. Fewer files also make each host's extract and clean-up of the FMU
#: quicker (every simulate_fmu call unzips it and deletes it again). The native
#: kernel's C sources stay out too: the FMU carries its libraries and the hash they
#: were built from (truck_crane.native_build). The Python API's modules (scenarios,
#: stability, ...) stay in: pythonfmu puts the FMU's resources/ first on a Python
#: host's sys.path, and processes the host starts later (dask's workers) inherit it,
#: so their `import truck_crane.stability` finds the FMU's copy of the package.
BUILD_ONLY = ("truck_crane/derivation", "crane_fmi/builder.py", "crane_fmi/model_description.py",
              "crane_fmi/ecos_command.py", "crane_fmi/slaves", "crane_fmi/tables/truck_crane_docs.py",
              "crane_fmi/tables/helper_docs.py", "crane_fmi/shim_build.py", "crane_fmi/shim_src",
              "truck_crane/generated/crane_eom.c", "truck_crane/native_src")


def _ignore_for(package: Path):
    """copytree's ignore for ``package``: caches, hidden files (e.g. a compiler's
    temporary output being written) and :data:`BUILD_ONLY`."""
    def ignore(directory, names):
        rel = Path(directory).relative_to(package.parent).as_posix()
        return [n for n in names if n == "__pycache__" or n.endswith(".pyc") or n.startswith(".")
                or f"{rel}/{n}" in BUILD_ONLY]
    return ignore


def _bytecode(entries: dict) -> dict:
    """Hash-checked .pyc files (this interpreter's version) for the archive's Python
    sources, so an FMU extracted afresh does not compile them on every instantiation
    (about 30 ms for TruckCrane). Other Python versions ignore them; a changed source
    fails the hash check and is compiled as usual."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="crane_pyc_") as tmp:
        for name, data in entries.items():
            if not (name.startswith("resources/") and name.endswith(".py")):
                continue
            src, pyc = Path(tmp) / "source.py", Path(tmp) / "source.pyc"
            src.write_bytes(data)
            py_compile.compile(str(src), cfile=str(pyc), dfile=name, doraise=True,
                               invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
            out[importlib.util.cache_from_source(name)] = pyc.read_bytes()
    return out


#: File in ``resources/`` naming the build, and one with a line ``<package> <SHA-256>``
#: per bundled package: what crane_fmi.pythonfmu_compat.BundleGuard reads to decide
#: which copy of a package an extraction runs on.
BUNDLE_DIGEST = f"resources/{compat.BUNDLE_DIGEST_FILE}"
PACKAGE_DIGESTS = f"resources/{compat.PACKAGE_DIGESTS_FILE}"


def _sources(entries: dict, prefix: str):
    """Names under ``prefix`` whose bytes are code or data, not bytecode derived from them."""
    return [n for n in sorted(entries) if n.startswith(prefix) and "/__pycache__/" not in n
            and not n.endswith(".pyc")]


def _digest(entries: dict, names) -> str:
    h = hashlib.sha256()
    for name in names:
        data = entries[name]
        h.update(f"{name}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()


def bundle_digest(entries: dict) -> str:
    """SHA-256 over the names and bytes of every source file in ``resources/`` (the
    slave module under its name from pythonfmu, the bundled packages and their
    digests; bytecode and the digest file itself excluded)."""
    return _digest(entries, [n for n in _sources(entries, "resources/") if n != BUNDLE_DIGEST])


def package_digests(entries: dict) -> dict:
    """{package: SHA-256 of its source files} for each folder in ``resources/``."""
    tops = sorted({n.split("/")[1] for n in entries if n.count("/") >= 2 and n.startswith("resources/")})
    return {top: _digest(entries, _sources(entries, f"resources/{top}/")) for top in tops}


def build_fmu(slave_script: PathLike, dest_dir: PathLike,
              project_files: Optional[Iterable[PathLike]] = None,
              requirements: Sequence[str] = ("numpy", "scipy"),
              quiet: bool = False) -> Path:
    """Build one FMU into ``dest_dir`` and return the path of the ``.fmu`` file.

    Parameters
    ----------
    slave_script : path
        Python file defining one ``TableSlave``/``Fmi2Slave`` class.  Inside the
        FMU it is the module ``<stem>_<first 16 hex digits of the bundle digest>``,
        so that each build's slave module is imported as itself, and its
        ``pythonfmu_compat.BOOTSTRAP_LINE`` is the bootstrap.
    dest_dir : path
        Output directory (created if missing).  The FMU is named after the
        class's ``modelName`` (the class name); an existing file is replaced.
    project_files : iterable of path, optional
        Packages or files copied to ``resources/``; default
        :data:`DEFAULT_PROJECT_PACKAGES`.
    requirements : sequence of str
        Lines of ``resources/requirements.txt`` (Python packages the host's
        interpreter must provide).
    quiet : bool
        If False, print where the FMU went and its contents.

    Returns
    -------
    pathlib.Path
    """
    compat.check_version()
    script = Path(slave_script).resolve()
    dest_dir = Path(dest_dir).resolve()
    dest_dir.mkdir(parents=True, exist_ok=True)
    slave_class = load_slave_class(script)
    table = getattr(slave_class, "variable_table")
    start, stop, step = getattr(slave_class, "default_experiment_values", (0.0, 10.0, 1e-3))
    packages = [Path(p).resolve() for p in (project_files if project_files is not None
                                              else DEFAULT_PROJECT_PACKAGES)]

    with tempfile.TemporaryDirectory(prefix="crane_fmu_") as tmp:
        staging = Path(tmp)
        staged = []
        for package in packages:  # stage without caches so the archive is reproducible
            target = staging / package.name
            if package.is_dir():
                import shutil
                shutil.copytree(package, target, ignore=_ignore_for(package))
            else:
                target.write_bytes(package.read_bytes())
            staged.append(target)
        req = staging / "requirements.txt"
        req.write_text("".join(f"{line}\n" for line in requirements))
        staged.append(req)
        fmu_path = Path(compat.build_isolated(script, dest_dir, staged))

    with zipfile.ZipFile(fmu_path) as zf:
        entries = {info.filename: zf.read(info.filename) for info in zf.infolist()}
    entries.pop(BUNDLE_DIGEST, None)
    slave = f"resources/{entries['resources/slavemodule.txt'].decode().strip()}.py"
    entries[slave] = compat.write_bootstrap(entries[slave].decode()).encode()
    entries[PACKAGE_DIGESTS] = "".join(f"{p} {d}\n" for p, d in package_digests(entries).items()).encode()
    digest = bundle_digest(entries)
    compat.unique_slave_module(entries, digest)
    entries.update(_bytecode(entries))
    entries[BUNDLE_DIGEST] = digest.encode()
    entries["modelDescription.xml"] = complete_model_description(
        entries["modelDescription.xml"], table,
        description=(slave_class.__doc__ or "").strip().splitlines()[0] if slave_class.__doc__ else None,
        default_experiment={"startTime": start, "stopTime": stop, "stepSize": step})
    install_shim(entries)       # the C shim in front of pythonfmu's library, GUID compiled in
    tmp_path = fmu_path.with_suffix(".fmu.tmp")
    # stored, not deflated: fmpy unzips the whole FMU at every simulate_fmu call, and
    # inflating 2.4 MB took 15 of its 23 ms (the file is 2.4 MB instead of 0.9)
    with zipfile.ZipFile(tmp_path, "w", zipfile.ZIP_STORED) as zf:
        for name in sorted(entries):
            zf.writestr(name, entries[name])
    tmp_path.replace(fmu_path)

    if not quiet:
        print(f"built {fmu_path}")
        for name in sorted(entries):
            print(f"  {name} ({len(entries[name])} bytes)")
    return fmu_path
