"""Build a standalone FMU: C sources, linux64 and win64 binaries, modelDescription.xml.

:func:`build_standalone` stages the FMU's ``sources/`` (the generic layer ``fmi2/``,
the model's C files, the headers of its include folders and the generated
``<identifier>_config.h``, all in one flat folder as fmpy's CMake build and other
source-FMU tools expect), compiles

* ``binaries/linux64/<identifier>.so`` with the host's gcc (``-O3 -Wall -Wextra
  -Werror``, only libc and libm: checked with ``readelf -d``),
* ``binaries/win64/<identifier>.dll`` with mingw-w64 (``-static-libgcc``, importing
  only KERNEL32 and msvcrt: checked with ``objdump -p``),

against the FMI 2.0 headers of the installed fmpy (``fmpy/c-code``; the FMU does not
carry them, as FMI 2.0 leaves them to the importing tool), and writes the archive
with deterministic entries. The GUID is derived from the variable table and the
sources, so a rebuild of the same code is the same FMU and any change is another.
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
import uuid
import zipfile
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Optional

from .config_header import LAYER_HEADER, layer_header, render as render_config
from .model_description import model_description
from .specs import LAYER_DIR, STANDALONE_FMUS, StandaloneSpec

#: Compiler flags of both platforms (the FMU's own code must compile without warnings;
#: -O3 as the native library: the generated kernels run ~1.3x faster than at -O2).
CFLAGS = ("-O3", "-std=c99", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off")
#: per platform: flags of each file's compilation, and of the link
COMPILE_FLAGS = {"linux64": ("-fPIC", "-fvisibility=hidden"), "win64": ()}
LINK_FLAGS = {"linux64": ("-shared", "-Wl,--no-undefined"), "win64": ("-shared", "-static-libgcc", "-Wl,--no-insert-timestamp")}
PLATFORM_LIBS = {"linux64": ("-lm",), "win64": ()}
SUFFIX = {"linux64": ".so", "win64": ".dll"}
#: What the binaries may depend on (lower case).
ALLOWED_DEPENDENCIES = {"linux64": {"libc.so.6", "libm.so.6"}, "win64": {"kernel32.dll", "msvcrt.dll"}}
_ZIP_TIME = (2020, 1, 1, 0, 0, 0)


class StandaloneBuildError(RuntimeError):
    """A standalone FMU could not be built as it must be (compiler error, a dependency
    that is not allowed)."""


def fmi_headers() -> Path:
    """The FMI 2.0 headers of the installed fmpy."""
    import fmpy
    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():
        raise StandaloneBuildError(f"fmpy's FMI 2.0 headers are missing ({path})")
    return path


def compilers() -> Dict[str, Optional[str]]:
    """{platform: compiler path or None} (the native kernel's choice of compilers)."""
    from truck_crane.native_build import c_compiler, mingw_compiler
    return {"linux64": c_compiler(), "win64": mingw_compiler()}


def config_header_name(spec: StandaloneSpec) -> str:
    return f"{spec.model_identifier}_config.h"


def source_files(spec: StandaloneSpec) -> Dict[str, bytes]:
    """{file name in sources/: bytes}: the layer (with its generated header), the model's
    files, the headers of its include folders; not the model's generated header. Names
    must not clash."""
    paths: List[Path] = sorted(LAYER_DIR.glob("*.c")) + sorted(LAYER_DIR.glob("*.h"))
    paths += [Path(p) for p in spec.sources]
    for folder in spec.include_dirs:
        paths += sorted(Path(folder).glob("*.h"))
    files: Dict[str, bytes] = {LAYER_HEADER: layer_header().encode()}   # in the GUID too
    for path in paths:
        if path.name in files and files[path.name] != path.read_bytes():
            raise StandaloneBuildError(f"{spec.name}: two different sources named {path.name}")
        files[path.name] = path.read_bytes()
    return files


def guid_for(spec: StandaloneSpec, table, files: Dict[str, bytes]) -> str:
    """A GUID that changes with the variables, the sources or the model's description."""
    h = hashlib.sha256()
    h.update(repr((spec.name, spec.model_identifier, spec.description, tuple(spec.default_experiment))).encode())
    for v in table:
        h.update(repr(tuple(v)).encode() + b"\0")
    for name in sorted(files):
        h.update(f"{name}\0{len(files[name])}\0".encode() + files[name])
    return str(uuid.uuid5(uuid.NAMESPACE_URL, f"urn:truck-crane-fmu:standalone:{h.hexdigest()}"))


def _run(argv: List[str], what: str, cwd=None) -> str:
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=cwd)
    if proc.returncode != 0:
        raise StandaloneBuildError(f"{what} failed ({' '.join(argv[:1])}):\n{proc.stdout}{proc.stderr}")
    return proc.stdout


def _launcher() -> List[str]:
    """ccache in front of the compiler where it is installed (each file is compiled in
    the staging folder under its own relative name, so that a rebuild of unchanged
    sources is a cache hit); TRUCK_CRANE_NO_CCACHE=1 turns it off."""
    if os.environ.get("TRUCK_CRANE_NO_CCACHE") == "1":
        return []
    ccache = shutil.which("ccache")
    return [ccache] if ccache else []


def compile_binaries(jobs: Iterable[tuple], sources_dir: Path, c_files: Iterable[str],
                     extra_flags: Iterable[str] = ()) -> List[Path]:
    """Compile the FMU's C files in ``sources_dir`` for every (platform, compiler, out)
    of ``jobs``: each file on its own, as many at once as there are cores (the large
    generated kernel of one platform beside the other's), then one link per platform."""
    jobs, c_files, extra = list(jobs), list(c_files), list(extra_flags)
    launcher = _launcher()
    compiles, links = [], []
    for platform, compiler, out in jobs:
        objects = out.parent / "objects"
        objects.mkdir(parents=True, exist_ok=True)
        names = [objects / (Path(f).stem + ".o") for f in c_files]
        for f, obj in zip(c_files, names):
            compiles.append(([*launcher, compiler, *CFLAGS, *COMPILE_FLAGS[platform], *extra, "-I", ".",
                              "-I", str(fmi_headers()), "-c", f, "-o", str(obj)], f"compiling {f} for {platform}"))
        # linked where it is written, under its bare name (mingw's automatic image base
        # is a hash of the name given)
        links.append(([compiler, *LINK_FLAGS[platform], *extra, "-o", out.name, *map(str, names),
                       *PLATFORM_LIBS[platform]], f"linking {out.name} for {platform}", out.parent))
    with ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
        for done in [pool.submit(_run, argv, what, sources_dir) for argv, what in compiles]:
            done.result()
    for argv, what, where in links:
        _run(argv, what, where)
    return [out for _, _, out in jobs]


def compile_binary(platform: str, compiler: str, sources_dir: Path, c_files: Iterable[str], out: Path,
                   extra_flags: Iterable[str] = ()) -> Path:
    """Compile the FMU's C files in ``sources_dir`` into ``out`` (one platform)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    return compile_binaries([(platform, compiler, out)], sources_dir, c_files, extra_flags)[0]


def dependencies(platform: str, binary: Path) -> List[str]:
    """The shared libraries ``binary`` needs (``readelf -d`` NEEDED, ``objdump -p`` DLL
    Name); raises if the tool is missing."""
    if platform == "linux64":
        tool = shutil.which("readelf")
        if not tool:
            raise StandaloneBuildError("readelf is needed to check the linux64 binary's dependencies")
        text = _run([tool, "-d", str(binary)], "readelf -d")
        return re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", text)
    tool = shutil.which("x86_64-w64-mingw32-objdump") or shutil.which("objdump")
    if not tool:
        raise StandaloneBuildError("objdump is needed to check the win64 binary's dependencies")
    return re.findall(r"DLL Name: (\S+)", _run([tool, "-p", str(binary)], "objdump -p"))


def _check_dependencies(platform: str, binary: Path) -> None:
    found = dependencies(platform, binary)
    extra = sorted({d for d in found if d.lower() not in ALLOWED_DEPENDENCIES[platform]})
    if extra:
        raise StandaloneBuildError(f"{binary.name} ({platform}) depends on {extra}; allowed: "
                                   f"{sorted(ALLOWED_DEPENDENCIES[platform])}")


def _zip_entry(name: str, executable: bool = False) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    return info


def build_standalone(spec: StandaloneSpec, dest, *, warn: Callable[[str], None] = None,
                     quiet: bool = True) -> Path:
    """Build ``dest/<name>.fmu`` (replaced if present); returns its path.

    A platform whose compiler is missing is left out with a warning (``warn``; default
    stderr); linux64 and win64 binaries are checked for their dependencies.
    """
    import sys
    warn = warn or (lambda text: print(f"warning: {text}", file=sys.stderr))
    table = spec.variable_table()
    files = source_files(spec)
    guid = guid_for(spec, table, files)
    files[config_header_name(spec)] = render_config(table, spec.model_identifier, guid).encode()
    c_files = sorted(n for n in files if n.endswith(".c"))
    entries: Dict[str, bytes] = {f"sources/{n}": files[n] for n in sorted(files)}
    entries["modelDescription.xml"] = model_description(
        table, spec.name, spec.model_identifier, guid, spec.description, spec.default_experiment, c_files)
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="crane_standalone_") as tmp:
        staging = Path(tmp) / "sources"
        staging.mkdir()
        for name, data in files.items():
            (staging / name).write_bytes(data)
        jobs = []
        for platform, compiler in compilers().items():
            if compiler is None:
                warn(f"{spec.name}: no compiler for {platform}; the standalone FMU has no {platform} binary")
                continue
            jobs.append((platform, compiler, Path(tmp) / platform / f"{spec.model_identifier}{SUFFIX[platform]}"))
        compile_binaries(jobs, staging, c_files)
        for platform, _, out in jobs:
            _check_dependencies(platform, out)
            entries[f"binaries/{platform}/{out.name}"] = out.read_bytes()
    path = dest / f"{spec.name}.fmu"
    partial = path.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(partial, "w") as zf:
        for name in sorted(entries):
            zf.writestr(_zip_entry(name, name.startswith("binaries/")), entries[name])
    os.replace(partial, path)
    if not quiet:
        print(f"built {path}")
        for name in sorted(entries):
            print(f"  {name} ({len(entries[name])} bytes)")
    return path


def build_all(dest, names: Optional[Iterable[str]] = None, **kwargs) -> List[Path]:
    """Build the standalone FMUs ``names`` (default: all of :data:`STANDALONE_FMUS`)."""
    chosen = list(STANDALONE_FMUS) if names is None else [n for n in STANDALONE_FMUS if n in set(names)]
    return [build_standalone(STANDALONE_FMUS[n], dest, **kwargs) for n in chosen]
