"""Which copy of the project's packages an FMU's slave module runs on.

A host may load several of our FMUs, and the same FMU extracted again and again
(fmpy deletes every extraction after its run), into one Python process.  pythonfmu
imports each slave module with the extraction's ``resources/`` first on
``sys.path`` but keeps the project modules that earlier FMUs imported.  The slave
modules therefore call this guard before their first project import
(:meth:`BundleGuard.drop_foreign_modules`) and check after it
(:meth:`BundleGuard.check`).

* Each build's slave module has a name of its own (``<stem>_<digest>``, written by
  :mod:`crane_fmi.builder`), so pythonfmu imports it afresh for each build instead of
  taking the class of a build it imported earlier.
* Modules from another FMU's resources, or whose files are gone, are dropped so that
  this FMU imports its own bundled copy.
* Except where the copy loaded is the same bytes as this FMU's
  (``resources/package_digests.txt``): an earlier extraction of the same build, or
  another FMU bundling the same package.  Those modules are reused even if their
  folder is gone, because pythonfmu never frees a slave class and a copy per
  extraction would stay alive (about 250-550 kB per ``simulate_fmu``).  A folder is
  registered only once its own bundle was imported from it, so a host-installed copy
  never qualifies.
* Python holds one module per name in a process, and the project's code imports
  some of its modules when first needed (inside functions).  Two different copies of
  one package cannot both be in use: the build whose lazy imports found the other's
  modules would run the other's code.  So the first copy of a package that runs in
  a process is the only one: a later build bundling other bytes of that package is
  refused.  It imports its own modules while its slave module is imported, the first
  build's modules are put back straight after, and its instances refuse
  initialization with a message naming both builds' digests
  (:attr:`BundleGuard.conflict`).
* pythonfmu takes a slave class it imported before without running its module again,
  so a later extraction of the same build would run the modules already loaded even
  with its own files deleted: :meth:`missing_in` checks at each initialization that
  the extraction being initialized holds a digest file and the file of every
  project module loaded from this build.
* Inside an FMU the code must be the bundled copy: a missing bundle must never
  silently run a package installed on the host.  :meth:`check` returns the refusal
  message; the slave refuses at initialization (an exception at import would crash the
  host inside pythonfmu).

The slave loads this file by its path (``crane_fmi`` itself may be another FMU's
cached copy at that point), so it imports nothing of the project.
"""
import abc
import ctypes
import os
import sys
import types

#: packages of this project whose cached modules the guard looks at
PROJECT_PACKAGES = ("crane_fmi", "crane_parts", "truck_crane")
#: module in sys.modules that holds the per-process registry
REGISTRY_MODULE = "_crane_fmu_bundles"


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
        with open(os.path.join(here, "bundle_digest.txt")) as f:
            return f.read().strip()
    except OSError:
        return ""


def _read_package_digests(here: str) -> dict:
    out = {}
    try:
        with open(os.path.join(here, "package_digests.txt")) as f:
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
    """The bundle of the slave module in folder ``here`` (an FMU's resources/, or the
    source tree's slaves/ folder, which bundles nothing)."""

    def __init__(self, here: str):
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
        (its ``bundle_digest.txt``) with the file of every project module this process
        loaded from this class's build (or from the same bytes in another FMU), else
        the refusal message.  About 100 stat calls: cheap against an initialization."""
        if not self.in_fmu:
            return ""
        if not resources:
            return "the host gave no resources folder: cannot check that this FMU's bundled code is present"
        resources = os.path.abspath(str(resources))
        if not _read_digest(resources):
            return (f"{os.path.join(resources, 'bundle_digest.txt')} is missing: this FMU's bundle is "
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


class ReusedSlaveClass(abc.ABCMeta):
    """Metaclass of an FMU's slave class: the class the slave module defined first.

    pythonfmu 0.7.0 runs the slave module's code again at every instantiation (in the
    cached module's namespace, with fresh locals, to find the class by its ``__mro__``)
    and keeps a list of that new class's ``__mro__`` alive (a reference it never
    releases), so every instantiation left one more class object behind. The class
    statement then gives the module's existing class of that name (this build's: the
    module name holds the build digest), and the new body is dropped.

    pythonfmu also releases a reference to the slave module's namespace it never took
    (``Py_DECREF(pGlobals)`` of ``PyModule_GetDict``'s borrowed reference) each time:
    the leaked classes' methods held it up before. One reference per run of the class
    statement is taken here instead, or the namespace is freed after a few
    instantiations (measured: a NameError in the 10th)."""

    def __new__(mcls, name, bases, namespace, **kwargs):
        module = sys.modules.get(namespace.get("__module__", ""))
        existing = getattr(module, name, None) if module is not None else None
        if isinstance(existing, abc.ABCMeta) and existing.__qualname__ == namespace.get("__qualname__"):
            cell = namespace.get("__classcell__")      # the body's super(): Python checks the cell
            if cell is not None:
                cell.cell_contents = existing
            # a reference never released, as the leaked classes' was: a list of them
            # would be freed at interpreter exit, and pythonfmu's exit-time teardown
            # runs after that
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(module.__dict__))
            return existing
        return super().__new__(mcls, name, bases, namespace, **kwargs)


# One metaclass object per process: pythonfmu's leaked __mro__ lists (above) also take
# every class bound in the slave module's namespace, the metaclass among them, and
# this file is loaded afresh at each instantiation.
ReusedSlaveClass = _holder().__dict__.setdefault("slave_metaclass", ReusedSlaveClass)
