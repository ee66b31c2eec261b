"""Which copy of the project's packages an FMU's slave module runs on.

A host may load several of our FMUs, and the same FMU extracted again and again
(fmpy deletes every extraction after its run), into one Python process.  pythonfmu
imports each slave module with the extraction's ``resources/`` first on
``sys.path`` but keeps the project modules that earlier FMUs imported.  The slave
modules therefore call this guard before their first project import
(:meth:`BundleGuard.drop_foreign_modules`) and check after it
(:meth:`BundleGuard.check`).

* Modules from another FMU's resources, or whose files are gone, are dropped so that
  this FMU imports its own bundled copy.
* Except the modules of an earlier extraction of the *same build* (same
  ``resources/bundle_digest.txt``, written by :mod:`crane_fmi.builder`): they are
  reused even if their folder is gone, because pythonfmu never frees a slave class
  and a copy per extraction would stay alive (about 250-550 kB per ``simulate_fmu``).
  A folder is registered for its digest only once its own bundle was imported from
  it, so a host-installed copy never qualifies and two builds never share a package
  they both bundle.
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
import os
import sys
import types

#: packages of this project whose cached modules the guard looks at
PROJECT_PACKAGES = ("crane_fmi", "crane_parts", "truck_crane")
#: module in sys.modules that holds the per-process registry digest -> folders
REGISTRY_MODULE = "_crane_fmu_bundles"


def _registry() -> dict:
    holder = sys.modules.get(REGISTRY_MODULE)
    if getattr(holder, "folders", None) is None:
        holder = types.ModuleType(REGISTRY_MODULE)
        holder.folders = {}
        sys.modules[REGISTRY_MODULE] = holder
    return holder.folders


def _read_digest(here: str) -> str:
    try:
        with open(os.path.join(here, "bundle_digest.txt")) as f:
            return f.read().strip()
    except OSError:
        return ""


def _under(path: str, folder: str) -> bool:
    return str(path).startswith(folder + os.sep)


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
        self.registry = _registry()
        self.old = tuple(self.registry.get(self.digest, ())) if self.digest else ()
        self.in_fmu = bool(here) and os.path.isfile(os.path.join(here, "slavemodule.txt"))

    def _reusable(self, module) -> bool:
        """Loaded from a registered folder this FMU may share: this build's, or another
        build's copy of a package this FMU does not bundle."""
        top = module.__name__.split(".")[0]
        file = getattr(module, "__file__", None) or ""
        paths = [file] if file else list(getattr(module, "__path__", None) or ())  # namespace packages
        for digest, folders in self.registry.items():
            if digest != self.digest and top in self.bundled:
                continue
            if any(_under(p, f) for f in folders for p in paths):
                return True
        return False

    def drop_foreign_modules(self) -> None:
        """Drop cached project modules that this FMU must import afresh from ``here``."""
        project = self.bundled | set(PROJECT_PACKAGES)
        for key in list(sys.modules):
            top = key.split(".")[0]
            if top not in project:
                continue
            module = sys.modules[key]
            if self._reusable(module):
                continue
            file = getattr(module, "__file__", None) or ""
            if not os.path.exists(file) or (top in self.bundled and not _under(file, self.here)):
                del sys.modules[key]

    def check(self, names) -> str:
        """After the slave's imports: '' if the modules ``names`` are this FMU's own
        bundled copies (or this build's reused ones), else the refusal message.  A
        folder whose bundle was imported afresh and complete is registered."""
        if not self.in_fmu:
            return ""
        problem, fresh = "", False
        for name in names:
            file = os.path.abspath(getattr(sys.modules.get(name), "__file__", None) or "?")
            own = _under(file, self.here)
            reused = name.split(".")[0] in self.bundled and any(_under(file, o) for o in self.old)
            if not (own or reused):
                problem = f"{name} is not bundled in this FMU ({self.here}); refusing the copy at {file}"
            fresh = fresh or own
        if self.digest and fresh and not problem and self.here not in self.old:
            self.registry[self.digest] = self.old + (self.here,)
        return problem

    def missing_in(self, resources) -> str:
        """'' if the extraction whose resources folder is ``resources`` holds a bundle
        (its ``bundle_digest.txt``) with the file of every project module this process
        loaded from this class's build, else the refusal message.  About 100 stat
        calls: cheap against an initialization.  (Another build of the same FMU in the
        process also runs the class imported first, pythonfmu's caching: not refused.)"""
        if not self.in_fmu:
            return ""
        if not resources:
            return "the host gave no resources folder: cannot check that this FMU's bundled code is present"
        resources = os.path.abspath(str(resources))
        if not _read_digest(resources):
            return (f"{os.path.join(resources, 'bundle_digest.txt')} is missing: this FMU's bundle is "
                    f"incomplete; refusing to run the modules loaded from {self.here}")
        folders = (self.here,) + tuple(self.registry.get(self.digest, ())) if self.digest else (self.here,)
        for name, module in list(sys.modules.items()):
            if name.partition(".")[0] not in PROJECT_PACKAGES:
                continue
            file = getattr(module, "__file__", None) or ""
            for folder in folders:
                if _under(file, folder):
                    own = resources + file[len(folder):]        # the same file in this extraction
                    if not os.path.isfile(own):
                        return (f"{name} is not bundled in this FMU ({own} is missing); refusing "
                                f"the copy loaded from {folder}")
                    break
        return ""
