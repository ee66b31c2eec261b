"""Assemble the SSP 1.0 archives ``dist/<system>.ssp`` from ``ssp/<system>/``.

The readable, versioned sources are ``ssp/<system>/SystemStructure.ssd``, the
scenario parameter sets ``*.ssv`` and the mappings ``*.ssm``.  This module adds
what must not be typed by hand:

* ``AD16.ssv``: the AD-16 parameter set, generated from
  :data:`truck_crane.parameters.PARAMETERS` (one place for the numbers);
* in every scenario set that parameterizes the ``Hydraulics`` component, the
  values computed from the crane's statics at build time
  (:func:`hydraulics_from_crane`): the cylinder force that holds the boom at
  t = 0 (``cylinder.initial_force``) and the cylinder's closed length and
  stroke from the crane's pivot geometry (``cylinder.retracted_length`` =
  pin-to-pin length at ``boom.angle_min``, ``cylinder.stroke`` = length change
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

SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
PROJECT = Path(__file__).resolve().parents[2]
SOURCES = PROJECT / "ssp"
SYSTEMS = ("luff_hydraulics", "load_limiter", "tyres")
AD16_FILE = "AD16.ssv"
AD16_SET = "AD-16"
HYDRAULICS = "Hydraulics."
CRANE = "Crane."

__all__ = ["SYSTEMS", "ad16_parameter_set", "hydraulics_from_crane", "build_package", "build_all"]


def _text(value) -> str:
    return repr(float(value)) if isinstance(value, float) else str(value)


def ad16_parameter_set() -> etree._ElementTree:
    """``ssv:ParameterSet`` named ``AD-16`` with every crane parameter (value, unit)."""
    from truck_crane.parameters import PARAMETERS

    root = etree.Element(f"{{{SSV}}}ParameterSet", nsmap={"ssv": SSV})
    root.set("version", "1.0")
    root.set("name", AD16_SET)
    listed = etree.SubElement(root, f"{{{SSV}}}Parameters")
    for p in PARAMETERS.values():
        entry = etree.SubElement(listed, f"{{{SSV}}}Parameter", name=p.name)
        if p.type == "Integer":
            etree.SubElement(entry, f"{{{SSV}}}Integer", value=str(int(p.value)))
        else:
            etree.SubElement(entry, f"{{{SSV}}}Real", value=_text(float(p.value)), unit=p.unit)
    return etree.ElementTree(root)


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


def _parameter_value(node):
    typed = node[0] if len(node) else None
    if typed is None:
        return None
    kind = etree.QName(typed).localname
    text = typed.get("value")
    if kind == "Real":
        return float(text)
    if kind == "Integer":
        return int(text)
    if kind == "Boolean":
        return text == "true"
    return text


def _complete_scenario(tree: etree._ElementTree) -> etree._ElementTree:
    """Add the build-time hydraulics values to a scenario set that binds ``Hydraulics.``."""
    root = tree.getroot()
    listed = root.find(f"{{{SSV}}}Parameters")
    names = {p.get("name"): p for p in listed.iter(f"{{{SSV}}}Parameter")}
    if not any(n.startswith(HYDRAULICS) for n in names):
        return tree
    crane = {n[len(CRANE):]: _parameter_value(p) for n, p in names.items() if n.startswith(CRANE)}
    computed = hydraulics_from_crane(crane)
    listed.append(etree.Comment(" computed by crane_cosim.ssp_packages from the crane's statics "
                                "and pivot geometry at package-build time "))
    for name, value in computed.items():
        full = HYDRAULICS + name
        if full in names:
            raise ValueError(f"{full} is computed at build time; remove it from the source .ssv")
        entry = etree.SubElement(listed, f"{{{SSV}}}Parameter", name=full)
        etree.SubElement(entry, f"{{{SSV}}}Real", value=_text(value),
                         unit="N" if name.endswith("force") else "m")
    return tree


def _fmu_sources(ssd_path: Path) -> list[str]:
    root = etree.parse(str(ssd_path)).getroot()
    return [c.get("source") for c in root.iter(f"{{{SSD}}}Component")]


def build_package(system: str, fmu_dir: Path, dest: Path, sources: Path = SOURCES) -> Path:
    """Write ``dest/<system>.ssp`` from ``sources/<system>/`` and the FMUs in ``fmu_dir``."""
    src = Path(sources) / system
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / f"{system}.ssp"
    write = dict(xml_declaration=True, encoding="UTF-8", pretty_print=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(src / "SystemStructure.ssd", "SystemStructure.ssd")
        archive.writestr(AD16_FILE, etree.tostring(ad16_parameter_set(), **write))
        for file in sorted(src.glob("*.ssm")):
            archive.write(file, file.name)
        for file in sorted(src.glob("*.ssv")):
            parser = etree.XMLParser(remove_blank_text=True)
            tree = _complete_scenario(etree.parse(str(file), parser))
            archive.writestr(file.name, etree.tostring(tree, **write))
        for source in _fmu_sources(src / "SystemStructure.ssd"):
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
