"""pythonfmu 0.7.0's behaviours that the project works around, in one module.

Each FMU carries pythonfmu's C++ wrapper (``binaries/<platform>/``, behind the shim
of :mod:`crane_fmi.shim_build`) and is built by pythonfmu's ``FmuBuilder``. Every
workaround below starts with a comment naming the pythonfmu behaviour it answers:
in the Python package (site-packages/pythonfmu) or in the wrapper's sources,
``src/pythonfmu/{PySlaveInstance.cpp,fmi2.cpp}`` of github.com/NTNU-IHB/PythonFMU
(commit 6e6f489; the installed 0.7.0 library carries the same strings).

:func:`check_version` refuses to build with a pythonfmu not in
:data:`SUPPORTED_VERSIONS`: the FMU carries the C++ wrapper of the version that built
it, and an upgrade means reading each workaround here against the new sources first.

Users: the slave scripts (one line, :data:`BOOTSTRAP_LINE`, which the builder replaces
by :data:`SLAVE_BOOTSTRAP` inside the FMU), :mod:`crane_fmi.builder`,
``crane_cosim.fmu_run.project_modules_kept``, ``crane_cosim.console`` and the tests'
conftest. Inside an FMU this file is loaded by its path (``crane_fmi`` may be another
FMU's cached copy at that point), so it imports nothing of the project.

Workarounds that stay where the code they shape is (for whoever reviews an upgrade):
``shim_src/fmi2_shim.c`` (GUID check, NULL arguments, String calls, nothing after
fmi2Fatal, libpython loaded globally, resource URIs, instance names, '%' in messages),
``slave_base.py`` (no exception reaches the wrapper, which answers fmi2Fatal and
keeps dangling pointers; pythonfmu's package imported without its builder) and
``model_description.py`` (what pythonfmu's modelDescription.xml lacks).
"""
import abc
import contextlib
import ctypes
import os
import sys
import types

#: the pythonfmu versions whose behaviours this module answers
SUPPORTED_VERSIONS = ("0.7.0",)
#: packages of this project that an FMU bundles and whose modules are looked after here
PROJECT_PACKAGES = ("crane_fmi", "crane_parts", "truck_crane")
#: module in sys.modules that holds the per-process registry (shared with older builds)
REGISTRY_MODULE = "_crane_fmu_bundles"
#: files in resources/ written by the builder: the build's digest, one line per package
BUNDLE_DIGEST_FILE = "bundle_digest.txt"
PACKAGE_DIGESTS_FILE = "package_digests.txt"


class UnsupportedPythonfmu(RuntimeError):
    """The installed pythonfmu is not one whose behaviours this module answers."""


def check_version(version=None) -> str:
    """The installed pythonfmu's version (or ``version``), if supported; else raise."""
    if version is None:
        import pythonfmu
        version = pythonfmu.__version__
    if version not in SUPPORTED_VERSIONS:
        raise UnsupportedPythonfmu(
            f"pythonfmu {version} is installed; crane_fmi's workarounds answer pythonfmu "
            f"{', '.join(SUPPORTED_VERSIONS)} ({__file__}): check each of them against the new "
            "version, then add it to SUPPORTED_VERSIONS")
    return version


# --- A build's own slave module name ---------------------------------------------
# pythonfmu: PySlaveInstance.cpp findClass() imports the slave module by the name in
# resources/slavemodule.txt (PyImport_ImportModule) and takes the class from what it
# gets, so a second build in a process gets the first build's cached module and class
# (NTNU-IHB/PythonFMU#228). Each build's module is named after its digest.
def unique_slave_module(entries: dict, digest: str) -> str:
    """Rename the archive's slave module to ``<stem>_<digest[:16]>`` (and slavemodule.txt)."""
    stem = entries["resources/slavemodule.txt"].decode().strip()
    name = f"{stem}_{digest[:16]}"
    entries[f"resources/{name}.py"] = entries.pop(f"resources/{stem}.py")
    entries["resources/slavemodule.txt"] = name.encode()
    return name


# --- The slave module's bootstrap ---------------------------------------------------
# pythonfmu: findClass() then compiles the slave module's file again and runs it
# (PyEval_EvalCode) with the cached module's dict as globals and a new dict as locals,
# at every instantiation. So the bootstrap is plain statements (a comprehension or a
# function body would read the first run's globals), and it takes the resources folder
# from sys.path[0] (the constructor inserts the current one there): the cached
# module's __file__ may be an extraction the host has deleted since.
#: the slave script's line that the builder replaces by SLAVE_BOOTSTRAP
BOOTSTRAP_LINE = ("from crane_fmi.pythonfmu_compat import SOURCE_TREE as _fmu  "
                  "# in an FMU: SLAVE_BOOTSTRAP\n")
SLAVE_BOOTSTRAP = '''\
# Written by crane_fmi.builder from crane_fmi/pythonfmu_compat.py (SLAVE_BOOTSTRAP), which
# says why: the packages bundled with *this* FMU, checked before the slave's imports.
import importlib.util as _importlib_util
import os as _os
import sys as _sys
import types as _types
_HERE = ""
for _d in (_sys.path[0], _os.path.dirname(_os.path.abspath(__file__))):
    if _os.path.isfile(_os.path.join(_d, _os.path.basename(__file__))):
        _HERE = _d
        break
_COMPAT = _os.path.join(_HERE, "crane_fmi", "pythonfmu_compat.py")
if _os.path.isfile(_COMPAT):
    _spec = _importlib_util.spec_from_file_location("_crane_pythonfmu_compat", _COMPAT)
    _compat = _importlib_util.module_from_spec(_spec)
    _spec.loader.exec_module(_compat)
    _fmu = _compat.SlaveBootstrap(_HERE)
else:   # refused at initialization (a default argument: bound in this run)
    def _missing(names, why=f"crane_fmi/pythonfmu_compat.py is not bundled in this FMU ({_HERE})"):
        return why
    _fmu = _types.SimpleNamespace(guard=None, metaclass=type, check=_missing)
'''


def write_bootstrap(source: str) -> str:
    """The slave script ``source`` with its :data:`BOOTSTRAP_LINE` replaced by
    :data:`SLAVE_BOOTSTRAP`; a script without that line is returned as it is."""
    lines = source.splitlines(keepends=True)
    found = [i for i, line in enumerate(lines) if line == BOOTSTRAP_LINE]
    if len(found) > 1:
        raise ValueError(f"the slave script has {len(found)} bootstrap lines, expected one")
    for i in found:
        lines[i] = SLAVE_BOOTSTRAP
    return "".join(lines)


class _SourceTree:
    """The bootstrap's answers outside an FMU (the source tree, the builder's imports):
    no bundle to guard, a plain class statement."""
    guard = None
    metaclass = type

    @staticmethod
    def check(names) -> str:
        return ""


SOURCE_TREE = _SourceTree()


class SlaveBootstrap:
    """What :data:`SLAVE_BOOTSTRAP` gives the slave module in folder ``here``:
    ``guard`` (its :class:`BundleGuard`), ``metaclass`` for its class and ``check``."""

    def __init__(self, here: str):
        self.guard = BundleGuard(here)
        self.guard.drop_foreign_modules()
        # pythonfmu: the constructor inserts resources/ at sys.path[0] at every
        # instantiation and never removes it (5,000 entries after 5,000 instances)
        if self.guard.in_fmu and sys.path:
            sys.path[1:] = [p for p in sys.path[1:] if p != sys.path[0]]
        # one metaclass object per process: pythonfmu's leaked __mro__ lists (see
        # ReusedSlaveClass) also take every class bound in the slave module's namespace,
        # the metaclass among them, and this file is loaded afresh at each instantiation
        self.metaclass = (_holder().__dict__.setdefault("slave_metaclass", ReusedSlaveClass)
                          if self.guard.in_fmu else type)

    def check(self, names) -> str:
        return self.guard.check(names)


# --- Which copy of the project's packages a slave runs on ---------------------------
# pythonfmu: the constructor inserts the FMU's resources/ at sys.path[0] and never
# removes it, and a host's interpreter is shared (PyState starts none when the host
# runs Python). So the slave's imports meet the project modules an earlier FMU or the
# host loaded, and the wrapper never frees a slave class (see ReusedSlaveClass), so a
# copy per extraction would stay alive (about 250-550 kB per fmpy simulate_fmu).
def _holder():
    """The per-process registry, shared by every build's copy of this file:
    ``folders`` {build digest: folders imported from}, ``copies`` {folder: {package:
    package digest}}, ``first`` {package: (package digest, build digest)} of the copy
    that runs in this process."""
    holder = sys.modules.get(REGISTRY_MODULE)
    if holder is None:
        holder = types.ModuleType(REGISTRY_MODULE)
        sys.modules[REGISTRY_MODULE] = holder
    for name in ("folders", "copies", "first"):
        if not isinstance(getattr(holder, name, None), dict):
            setattr(holder, name, {})
    return holder


def _read_digest(here: str) -> str:
    try:
        with open(os.path.join(here, BUNDLE_DIGEST_FILE)) as f:
            return f.read().strip()
    except OSError:
        return ""


def _read_package_digests(here: str) -> dict:
    out = {}
    try:
        with open(os.path.join(here, PACKAGE_DIGESTS_FILE)) as f:
            for line in f:
                name, _, digest = line.strip().partition(" ")
                if name and digest:
                    out[name] = digest
    except OSError:
        pass
    return out


def _under(path: str, folder: str) -> bool:
    return str(path).startswith(folder + os.sep)


def _paths(module) -> list:
    file = getattr(module, "__file__", None) or ""
    return [file] if file else list(getattr(module, "__path__", None) or ())  # namespace packages


class BundleGuard:
    """The bundle of the slave module in folder ``here`` (an FMU's resources/, or any
    other folder, which bundles nothing).

    * Modules from another FMU's resources, or whose files are gone, are dropped so
      that this FMU imports its own bundled copy (:meth:`drop_foreign_modules`).
    * Except where the copy loaded is the same bytes as this FMU's (package digests):
      an earlier extraction of the same build, or another FMU bundling the same
      package. Those are reused even if their folder is gone. A folder is registered
      only once its own bundle was imported from it, so a host's copy never qualifies.
    * Python holds one module per name, and the project imports some modules when
      first needed, so two copies of one package cannot both be in use: the first copy
      that runs in a process is the only one. A later build bundling other bytes
      imports its own modules while its slave module is imported, the first build's
      are put back straight after, and its instances refuse initialization naming both
      builds' digests (:attr:`conflict`).
    * A later extraction of a build whose class pythonfmu reuses would run the modules
      already loaded even with its own files deleted: :meth:`missing_in` checks at each
      initialization that the extraction holds its digest file and every module's file.
    * Inside an FMU the code must be the bundled copy, never one installed on the host:
      :meth:`check` returns the refusal message; the slave refuses at initialization.
    """

    def __init__(self, here: str):
        # pythonfmu: without the shim, the folder is fmuResourceLocation less "file://",
        # as the host wrote it: a trailing slash (fmusim's) stays, and __file__ has none
        here = os.path.normpath(here) if here else ""
        self.here = here
        # every folder in resources/ counts (truck_crane is a namespace package)
        self.bundled = {n for n in (os.listdir(here) if here else ())
                        if n != "pythonfmu" and not n.startswith((".", "_"))
                        and os.path.isdir(os.path.join(here, n))}
        self.digest = _read_digest(here) if here else ""
        self.packages = _read_package_digests(here) if here else {}
        holder = _holder()
        self.registry, self.copies, self.first = holder.folders, holder.copies, holder.first
        self.old = tuple(self.registry.get(self.digest, ())) if self.digest else ()
        self.in_fmu = bool(here) and os.path.isfile(os.path.join(here, "slavemodule.txt"))
        self._stashed = None
        #: '' or why this build must not run in this process (another build's copy of
        #: a package it bundles runs here already)
        self.conflict = self._conflict() if self.in_fmu else ""

    def _conflict(self) -> str:
        for package in sorted(self.bundled & set(PROJECT_PACKAGES)):
            seen = self.first.get(package)
            mine = self.packages.get(package, "")
            if seen is not None and seen[0] != mine:
                return (f"this FMU (build {self.digest or '(no digest)'}) bundles {package} "
                        f"{mine[:16] or '(no digest)'}, but this process already runs build {seen[1]}'s "
                        f"{package} {seen[0][:16]}: one process can run only one copy of a package (Python "
                        f"imports each module once), so this build is refused; run it in another process")
        return ""

    def _same_copy(self, module, top: str) -> bool:
        """Loaded from a registered folder whose copy of ``top`` is this FMU's (same bytes)."""
        mine = self.packages.get(top)
        if not mine:
            return False
        paths = _paths(module)
        return any(copies.get(top) == mine and any(_under(p, folder) for p in paths)
                   for folder, copies in self.copies.items())

    def _reusable(self, module) -> bool:
        """Loaded from a registered folder this FMU may share: the same bytes as its own
        copy, or another build's copy of a package this FMU does not bundle."""
        top = module.__name__.split(".")[0]
        if top in self.bundled:
            if self._same_copy(module, top):
                return True
            paths = _paths(module)   # this build's folders (a build without package digests)
            return any(_under(p, f) for f in self.old for p in paths)
        paths = _paths(module)
        return any(_under(p, f) for f in self.copies for p in paths) or \
            any(_under(p, f) for folders in self.registry.values() for f in folders for p in paths)

    def drop_foreign_modules(self) -> None:
        """Drop cached project modules that this FMU must import afresh from ``here``.
        For a refused build (:attr:`conflict`) they are put aside and :meth:`check` puts
        them back, so that the build running here keeps its own."""
        project = self.bundled | set(PROJECT_PACKAGES)
        if self.conflict:
            self._stashed = {k: m for k, m in sys.modules.items() if k.split(".")[0] in project}
            for key in self._stashed:
                del sys.modules[key]
            return
        for key in list(sys.modules):
            top = key.split(".")[0]
            if top not in project:
                continue
            module = sys.modules[key]
            if self._reusable(module):
                if top in self.bundled:
                    self._search_here(module)
                continue
            file = getattr(module, "__file__", None) or ""
            if not os.path.exists(file) or (top in self.bundled and not _under(file, self.here)):
                del sys.modules[key]

    def _search_here(self, package) -> None:
        """A reused package finds the submodules not imported yet in this extraction
        (the same bytes), first: the folder it was loaded from may be gone, e.g. another
        FMU's extraction that its host deleted after the run."""
        path = getattr(package, "__path__", None)
        file = getattr(package, "__file__", None) or ""
        if not isinstance(path, list) or not file:  # a module, or a namespace package (follows sys.path)
            return
        for folder in self.copies:          # the folder it was imported from, by its __init__.py
            if _under(file, folder):
                here = self.here + os.path.dirname(file)[len(folder):]
                if os.path.isdir(here):
                    path[:] = [here] + [p for p in path if p != here and os.path.isdir(p)]
                return

    def check(self, names) -> str:
        """After the slave's imports: '' if the modules ``names`` are this FMU's own
        bundled copies (or the same bytes loaded before), else the refusal message.  A
        folder whose bundle was imported afresh and complete is registered."""
        if not self.in_fmu:
            return ""
        if self.conflict:
            self._put_back()
            return self.conflict
        problem, fresh = "", False
        for name in names:
            module = sys.modules.get(name)
            file = os.path.abspath(getattr(module, "__file__", None) or "?")
            top = name.split(".")[0]
            own = _under(file, self.here)
            reused = top in self.bundled and module is not None and (
                self._same_copy(module, top) or any(_under(file, o) for o in self.old))
            if not (own or reused):
                problem = f"{name} is not bundled in this FMU ({self.here}); refusing the copy at {file}"
            fresh = fresh or own
        if self.digest and fresh and not problem:
            if self.here not in self.old:
                self.registry[self.digest] = self.old + (self.here,)
            self.copies[self.here] = dict(self.packages)
        if not problem:
            for package in self.bundled & set(PROJECT_PACKAGES):
                self.first.setdefault(package, (self.packages.get(package, ""), self.digest))
        return problem

    def _put_back(self) -> None:
        """The refused build's modules out of sys.modules, the running build's back in."""
        project = self.bundled | set(PROJECT_PACKAGES)
        for key in [k for k in sys.modules if k.split(".")[0] in project]:
            del sys.modules[key]
        sys.modules.update(self._stashed or {})
        self._stashed = None

    def _folders_for(self, top: str) -> tuple:
        """Folders whose files of package ``top`` are this build's: its own extractions
        and registered folders holding the same bytes of ``top``."""
        mine = self.packages.get(top)
        same = tuple(f for f, copies in self.copies.items() if mine and copies.get(top) == mine)
        return (self.here,) + tuple(self.registry.get(self.digest, ())) + same

    def missing_in(self, resources) -> str:
        """'' if the extraction whose resources folder is ``resources`` holds a bundle
        (its digest file) with the file of every project module this process loaded
        from this class's build (or from the same bytes in another FMU), else the
        refusal message.  About 100 stat calls: cheap against an initialization."""
        if not self.in_fmu:
            return ""
        if not resources:
            return "the host gave no resources folder: cannot check that this FMU's bundled code is present"
        resources = os.path.abspath(str(resources))
        if not _read_digest(resources):
            return (f"{os.path.join(resources, BUNDLE_DIGEST_FILE)} is missing: this FMU's bundle is "
                    f"incomplete; refusing to run the modules loaded from {self.here}")
        folders = {}
        for name, module in list(sys.modules.items()):
            top = name.partition(".")[0]
            if top not in PROJECT_PACKAGES:
                continue
            if top not in folders:
                folders[top] = self._folders_for(top) if self.digest else (self.here,)
            file = getattr(module, "__file__", None) or ""
            for folder in folders[top]:
                if _under(file, folder):
                    own = resources + file[len(folder):]        # the same file in this extraction
                    if not os.path.isfile(own):
                        return (f"{name} is not bundled in this FMU ({own} is missing); refusing "
                                f"the copy loaded from {folder}")
                    break
        return ""


# --- One slave class per build ---------------------------------------------------
# pythonfmu: findClass() keeps a list of each run's class's __mro__ alive
# (PySequence_List, never released), so every instantiation left one more class
# behind; and it releases a reference to the module's namespace it never took
# (Py_DECREF(pGlobals) of PyModule_GetDict's borrowed reference), which the leaked
# classes' methods used to hold up.
class ReusedSlaveClass(abc.ABCMeta):
    """Metaclass of an FMU's slave class: the class statement gives the class the slave
    module defined first (this build's: the module name holds the build digest), and
    the new body is dropped. One reference to the module's namespace is taken per run
    of the class statement, or the namespace is freed after a few instantiations
    (measured: a NameError in the 10th)."""

    def __new__(mcls, name, bases, namespace, **kwargs):
        module = sys.modules.get(namespace.get("__module__", ""))
        existing = getattr(module, name, None) if module is not None else None
        if isinstance(existing, abc.ABCMeta) and existing.__qualname__ == namespace.get("__qualname__"):
            # a reference never released, as the leaked classes' was: a list of them
            # would be freed at interpreter exit, and pythonfmu's exit-time teardown
            # runs after that
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(module.__dict__))
            frame = sys._getframe(1)
            bound = existing
            if frame.f_locals is not frame.f_globals:   # findClass's re-run, in its own namespace
                bound = _find_class_namespace(frame.f_locals, existing)
            cell = namespace.get("__classcell__")      # the body's super(): Python checks the cell
            if cell is not None:
                cell.cell_contents = bound
            return bound
        return super().__new__(mcls, name, bases, namespace, **kwargs)


# pythonfmu: findClass() leaks, for every class in the re-run's namespace, a list of its
# __mro__ and the repr of each entry with its UTF-8 bytes (3.9 kB per instantiation of
# TruckCrane, whose script imports six more classes; 1.0 kB with the slave class alone).
# It takes only the name of the class whose __mro__ has Fmi2Slave deepest and gets the
# class from the module by that name. So the re-run's namespace (a module body's locals
# are that dict itself) is left with one class, a stand-in of that name made once, whose
# __mro__ is (stand-in, Fmi2Slave) and whose repr is one string: its leak is then a
# 2-entry list, Fmi2Slave's repr and two bytes objects (about 0.35 kB).
class _FindClassStandIn(abc.ABCMeta):
    """Metaclass of the stand-ins: a two-entry MRO and a repr made once."""

    def mro(cls):
        return (cls, *cls.__bases__)

    def __repr__(cls):
        return cls.__dict__["_repr"]


_STAND_INS = {}


def _find_class_namespace(names: dict, slave_class):
    """Drop the classes from findClass's namespace ``names``; the stand-in of
    ``slave_class`` for the class statement to bind there."""
    for key in [k for k, v in names.items() if isinstance(v, type)]:
        del names[key]
    stand_in = _STAND_INS.get(slave_class)
    if stand_in is None:
        base = next(b for b in slave_class.__mro__ if b.__name__ == "Fmi2Slave")
        stand_in = _STAND_INS[slave_class] = _FindClassStandIn(slave_class.__name__, (base,), {
            "__module__": slave_class.__module__, "__qualname__": slave_class.__qualname__,
            "_repr": f"<class '{slave_class.__module__}.{slave_class.__qualname__}'>"})
    return stand_in


# --- The builder without side effects ------------------------------------------------
# pythonfmu: FmuBuilder.build_FMU puts the script's folder first on sys.path and
# imports the script as a top-level module named after its stem (get_model_class),
# and leaves both behind. A process that builds an FMU and then loads it would run the
# source tree's slave: findClass gets the cached module of that name.
def build_isolated(script, dest_dir, project_files):
    """``FmuBuilder.build_FMU(script, dest_dir, project_files)`` with sys.path and
    sys.modules as they were (the path of the FMU)."""
    from pythonfmu.builder import FmuBuilder
    path_before, had_module = list(sys.path), script.stem in sys.modules
    try:
        return FmuBuilder.build_FMU(script, dest=dest_dir, project_files=project_files)
    finally:
        sys.path[:] = [p for p in sys.path if p in path_before or p != str(script.parent)]
        if not had_module:  # imported from the script or from pythonfmu's staging copy
            sys.modules.pop(script.stem, None)


# --- The host's own modules ----------------------------------------------------------
# pythonfmu: an FMU loaded into a Python host runs in the host's interpreter, and its
# slave module replaces the project's modules by the FMU's bundled copies (BundleGuard)
# in an extraction folder that the host deletes later; the constructor's sys.path
# insert stays too. A host that imports project modules afterwards puts its own back.
class HostModules:
    """This process's modules of ``packages`` now (and sys.path if ``path``), to be put
    back by :meth:`restore`. The slaves keep their references to their copies."""

    def __init__(self, packages=PROJECT_PACKAGES, path=False):
        self.packages = tuple(packages)
        self.modules = {k: m for k, m in sys.modules.items() if k.split(".")[0] in self.packages}
        self.path = list(sys.path) if path else None

    def restore(self) -> None:
        for k in [k for k in sys.modules if k.split(".")[0] in self.packages]:
            del sys.modules[k]
        sys.modules.update(self.modules)
        if self.path is not None:
            sys.path[:] = self.path


@contextlib.contextmanager
def project_modules_kept(packages=PROJECT_PACKAGES):
    """Undo what loading or building a pythonfmu FMU does to ``sys.modules``."""
    saved = HostModules(packages)
    try:
        yield
    finally:
        saved.restore()


# --- The end of a process ------------------------------------------------------------
# pythonfmu: the library's destructor (onLibraryUnload -> finalizePythonInterpreter)
# assigns the static shared_ptr pyState after the C++ static destructors may have
# destroyed it: some processes abort at exit ("corrupted double-linked list", also
# NTNU-IHB/PythonFMU#228) after a run that succeeded. Python's own exit handlers run,
# then the process ends without the libraries' destructors.
def exit_process(status: int) -> None:
    """End the process with ``status`` after atexit handlers and a flush, via ``os._exit``."""
    import atexit
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)
