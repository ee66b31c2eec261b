"""Assemble the SSP 1.0 archives ``dist/<system>.ssp`` from ``ssp/<system>/``.

The readable, versioned sources are ``ssp/<system>/*.ssd`` (``SystemStructure.ssd``
and its variants, SSP 1.0 section 8: further .ssd files in the archive root) and
the parameter sets ``*.ssv``.  Every component binds exactly one set whose names
are the FMU's own variable names, in the FMU's units (no prefix, no mapping), so
that every SSP 1.0 engine reads the same values, including engines that apply
only a component's first binding (libcosim) or read no parameter mapping; every
set of a package is named after its system, so that Ecos, which applies sets by
name, reads each variant as written with ``init(<system>)``.

This module adds what must not be typed by hand:

* the crane's set (the binding of the TruckCrane component) is completed with
  every other AD-16 parameter from :data:`truck_crane.parameters.PARAMETERS`
  (one place for the numbers), the scenario's values taking precedence;
* the set bound to the LuffHydraulics component, computed from the crane's
  statics at build time (:func:`hydraulics_from_crane`): the cylinder force that
  holds the boom at t = 0 (``cylinder.initial_force``) and the cylinder's closed
  length and stroke from the crane's pivot geometry (``cylinder.retracted_length``
  = pin-to-pin length at ``boom.angle_min``, ``cylinder.stroke`` = length change
  to ``boom.angle_max``);
* the built FMUs under ``resources/``.

Usage::

    python -m crane_cosim.ssp_packages [--fmus dist] [--dest dist] [SYSTEM ...]
"""
from __future__ import annotations

import argparse
import zipfile
from pathlib import Path

import numpy as np
from lxml import etree

from . import shipped

SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
PROJECT = Path(__file__).resolve().parents[2]
SOURCES = PROJECT / "ssp"
SYSTEMS = ("luff_hydraulics", "load_limiter", "tyres")
AD16_SET = "AD-16"
CRANE_FMU = "TruckCrane.fmu"
HYDRAULICS_FMU = "LuffHydraulics.fmu"
BUILD_COMMAND = shipped.BUILD_COMMAND
"""How a user builds the FMUs and the archives into dist/ (quoted in error messages)."""

__all__ = ["SYSTEMS", "BUILD_COMMAND", "ad16_parameter_set", "hydraulics_from_crane", "build_package", "build_all",
           "check_variant_names", "generated_sources", "system_fmus"]


def _text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value)) if isinstance(value, float) else str(value)


def _parameter_set(name: str, entries, comment: str | None = None) -> etree._ElementTree:
    """``ssv:ParameterSet`` from ``(name, type, value, unit)`` entries."""
    root = etree.Element(f"{{{SSV}}}ParameterSet", nsmap={"ssv": SSV})
    root.set("version", "1.0")
    root.set("name", name)
    if comment:
        root.addprevious(etree.Comment(comment))
    listed = etree.SubElement(root, f"{{{SSV}}}Parameters")
    for parameter, kind, value, unit in entries:
        entry = etree.SubElement(listed, f"{{{SSV}}}Parameter", name=parameter)
        typed = etree.SubElement(entry, f"{{{SSV}}}{kind}", value=_text(value))
        if unit and kind == "Real":
            typed.set("unit", unit)
    return etree.ElementTree(root)


def _ad16_entries():
    from truck_crane.parameters import PARAMETERS

    return [(p.name, "Integer" if p.type == "Integer" else "Real",
             int(p.value) if p.type == "Integer" else float(p.value), p.unit) for p in PARAMETERS.values()]


def ad16_parameter_set() -> etree._ElementTree:
    """``ssv:ParameterSet`` named ``AD-16`` with every crane parameter (value, unit)."""
    return _parameter_set(AD16_SET, _ad16_entries())


def hydraulics_from_crane(crane_overrides: dict) -> dict:
    """Hydraulics parameters that follow from the crane (SI units).

    Parameters
    ----------
    crane_overrides : dict
        Crane parameter overrides of the scenario (``luff.mode`` is ignored:
        the static force is the kinematic-mode ``luff.cylinder_force_required``
        at t = 0, which in force mode is what the cylinder must supply).

    Returns
    -------
    dict
        ``cylinder.initial_force`` [N], ``cylinder.retracted_length`` [m],
        ``cylinder.stroke`` [m].
    """
    from truck_crane.model import CraneModel
    from truck_crane.signals import OUTPUT_INDEX
    from truck_crane.simulator import CraneSimulator

    static = {**crane_overrides, "luff.mode": 0}
    simulator = CraneSimulator(static)
    simulator.initialize()
    force = float(simulator.outputs()[OUTPUT_INDEX["luff.cylinder_force_required"]])
    model = CraneModel(static)

    def length(angle):
        q = np.zeros(18)
        q[12] = angle
        return float(model.eom.cylinder(q, model.p)[0])

    closed, extended = length(model.par["boom.angle_min"]), length(model.par["boom.angle_max"])
    return {"cylinder.initial_force": force, "cylinder.retracted_length": closed,
            "cylinder.stroke": extended - closed}


def _read_entries(path: Path):
    """``(set name, [(name, type, value, unit)])`` of a source .ssv."""
    root = etree.parse(str(path)).getroot()
    entries = []
    for node in root.iter(f"{{{SSV}}}Parameter"):
        typed = node[0]
        kind, text = etree.QName(typed).localname, typed.get("value")
        value = float(text) if kind == "Real" else int(text) if kind == "Integer" else text == "true"
        entries.append((node.get("name"), kind, value, typed.get("unit")))
    return root.get("name"), entries


def _crane_set(path: Path) -> etree._ElementTree:
    """The crane's scenario set completed with every other AD-16 parameter."""
    name, scenario = _read_entries(path)
    ad16 = {entry[0]: entry for entry in _ad16_entries()}
    unknown = [entry[0] for entry in scenario if entry[0] not in ad16]
    if unknown:
        raise ValueError(f"{path}: {unknown} are not TruckCrane parameters")
    overrides = {entry[0]: entry for entry in scenario}
    merged = [overrides.get(parameter, entry) for parameter, entry in ad16.items()]
    comment = (f" {path.name}: the scenario values of ssp/{path.parent.name}/{path.name} and every other "
               "AD-16 parameter (truck_crane/data/ad16.toml), written by crane_cosim.ssp_packages ")
    return _parameter_set(name, merged, comment)


def _hydraulics_set(crane_source: Path, system: str) -> etree._ElementTree:
    _, scenario = _read_entries(crane_source)
    computed = hydraulics_from_crane({entry[0]: entry[2] for entry in scenario})
    entries = [(name, "Real", value, "N" if name.endswith("force") else "m") for name, value in computed.items()]
    comment = (f" LuffHydraulics set of {system}, computed by crane_cosim.ssp_packages from the crane "
               f"({crane_source.name}: static luff cylinder force at t = 0, pivot geometry) ")
    return _parameter_set(system, entries, comment)


def _bindings(ssd_path: Path):
    """``[(component FMU file name, binding source)]`` of an ssd's components."""
    root = etree.parse(str(ssd_path)).getroot()
    found = []
    for component in root.iter(f"{{{SSD}}}Component"):
        for binding in component.iterfind(f"{{{SSD}}}ParameterBindings/{{{SSD}}}ParameterBinding"):
            found.append((Path(component.get("source")).name, binding.get("source")))
    return found


def _fmu_sources(ssd_path: Path) -> list[str]:
    root = etree.parse(str(ssd_path)).getroot()
    return [c.get("source") for c in root.iter(f"{{{SSD}}}Component")]


def system_fmus(system: str, sources: Path = SOURCES) -> list[str]:
    """Model names of the FMUs the package ``system`` carries (any of its .ssd files)."""
    src = Path(sources) / system
    return sorted({Path(s).stem for ssd in sorted(src.glob("*.ssd")) for s in _fmu_sources(ssd)})


def generated_sources(source_dir: Path) -> dict:
    """Files of a package that the build writes: ``{name in archive: what it is}``.

    Parameters
    ----------
    source_dir : path-like
        ``ssp/<system>/``.
    """
    source_dir = Path(source_dir)
    out = {}
    for ssd in sorted(source_dir.glob("*.ssd")):
        for fmu, source in _bindings(ssd):
            if fmu == HYDRAULICS_FMU:
                out[source] = "the LuffHydraulics set computed from the crane's statics"
            elif fmu == CRANE_FMU:
                out[source] = "the crane's scenario set completed with the AD-16 parameters"
        for source in _fmu_sources(ssd):
            out[source] = "the built FMU"
    return out


def check_variant_names(ssd_paths) -> None:
    """Refuse .ssd files of one package that share a ``name``: OMSimulator holds a
    package's variants by that name and refuses the second ("Another variant with
    name ... already exists")."""
    seen = {}
    for path in ssd_paths:
        name = etree.parse(str(path)).getroot().get("name")
        if name in seen:
            raise ValueError(f"{path}: name={name!r} is also the name of {seen[name]}; every .ssd of a "
                             "package needs its own name")
        seen[name] = Path(path).name


def build_package(system: str, fmu_dir: Path, dest: Path, sources: Path = SOURCES) -> Path:
    """Write ``dest/<system>.ssp`` from ``sources/<system>/`` and the FMUs in ``fmu_dir``.

    Parameters
    ----------
    system : str
        Folder name under ``sources``.
    fmu_dir : path-like
        Folder with ``TruckCrane.fmu``, ``LuffHydraulics.fmu``, ``CraneController.fmu``.
    dest : path-like
        Output folder (created).

    Returns
    -------
    pathlib.Path
        The archive.
    """
    src = Path(sources) / system
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / f"{system}.ssp"
    write = dict(xml_declaration=True, encoding="UTF-8", pretty_print=True)
    ssds = sorted(src.glob("*.ssd"))
    if not (src / "SystemStructure.ssd").is_file():
        raise FileNotFoundError(f"{src}: no SystemStructure.ssd")
    check_variant_names(ssds)
    members = {}
    for ssd in ssds:
        members[ssd.name] = ssd.read_bytes()
        bindings = _bindings(ssd)
        crane = [source for fmu, source in bindings if fmu == CRANE_FMU]
        for fmu, source in bindings:
            if fmu == CRANE_FMU:
                members[source] = etree.tostring(_crane_set(src / source), **write)
            elif fmu == HYDRAULICS_FMU:
                if len(crane) != 1:
                    raise ValueError(f"{ssd}: the hydraulics set needs exactly one crane binding, found {crane}")
                members[source] = etree.tostring(_hydraulics_set(src / crane[0], system), **write)
            else:
                members[source] = (src / source).read_bytes()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        for name in sorted(members):
            archive.writestr(name, members[name])
        for source in sorted({s for ssd in ssds for s in _fmu_sources(ssd)}):
            archive.write(Path(fmu_dir) / Path(source).name, source)
    return out


def build_all(fmu_dir: Path, dest: Path, systems=SYSTEMS) -> list[Path]:
    """Build every system's archive; returns their paths."""
    return [build_package(s, fmu_dir, dest) for s in systems]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Assemble dist/<system>.ssp from ssp/<system>/.")
    parser.add_argument("systems", nargs="*", help=f"systems to build (default: all of {', '.join(SYSTEMS)})")
    parser.add_argument("--fmus", default=str(PROJECT / "dist"), help="folder with the built FMUs")
    parser.add_argument("--dest", default=str(PROJECT / "dist"))
    args = parser.parse_args(argv)
    unknown = set(args.systems) - set(SYSTEMS)
    if unknown:
        parser.error(f"unknown system(s) {sorted(unknown)}; choose from {SYSTEMS}")
    for path in build_all(Path(args.fmus), Path(args.dest), args.systems or SYSTEMS):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
