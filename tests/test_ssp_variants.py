"""Every .ssd of a package has its own name (issue 23 item 7).

OMSimulator's Python API holds a package's variants by the ssd:SystemStructureDescription
name and refuses a second one of the same name ("Another variant with name 'load_limiter'
already exists"). That every engine we run still reads the variants is
tests/test_ssp_systems.py::test_engines_agree.
"""
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from crane_cosim import ssp_packages
from standalone_truck_crane_lib import FLAVOURS, flavour_dirs  # noqa: F401  (session fixture)

ROOT = Path(__file__).resolve().parents[1]


def _names(documents):
    """{file name: the name attribute of its root} of (file name, bytes) pairs."""
    return {name: etree.fromstring(data).get("name") for name, data in documents}


def _assert_distinct(where, names):
    assert len(names) >= 1 and all(names.values()), (where, names)
    assert len(set(names.values())) == len(names), f"{where}: .ssd files share a name: {names}"


@pytest.mark.parametrize("system", ssp_packages.SYSTEMS)
def test_every_ssd_of_a_package_source_has_its_own_name(system):
    folder = ROOT / "ssp" / system
    names = _names((p.name, p.read_bytes()) for p in sorted(folder.glob("*.ssd")))
    _assert_distinct(folder, names)
    assert names["SystemStructure.ssd"] == system
    for file_name, name in names.items():      # a variant is named as its file
        if file_name != "SystemStructure.ssd":
            assert name == Path(file_name).stem


def test_every_ssd_of_a_built_archive_has_its_own_name(flavour_dirs):  # noqa: F811
    checked = 0
    for flavour in FLAVOURS:
        for package in sorted(flavour_dirs[flavour].glob("*.ssp")):
            with zipfile.ZipFile(package) as archive:
                ssds = [n for n in archive.namelist() if n.endswith(".ssd")]
                names = _names((n, archive.read(n)) for n in ssds)
            _assert_distinct(package, names)
            checked += len(names)
    assert checked >= 2 * 5          # 3 packages, 2 variants, both flavours


def test_the_package_build_refuses_ssd_files_that_share_a_name(tmp_path):
    source = tmp_path / "sources" / "tyres"
    source.mkdir(parents=True)
    for path in (ROOT / "ssp" / "tyres").iterdir():
        (source / path.name).write_bytes(path.read_bytes())
    # a variant that kept the system's name, as limiter_off.ssd and hold.ssd did
    (source / "heavy.ssd").write_bytes((source / "SystemStructure.ssd").read_bytes())
    with pytest.raises(ValueError, match=r"heavy\.ssd: name='tyres' is also the name of SystemStructure\.ssd"):
        ssp_packages.build_package("tyres", tmp_path / "no_fmus_needed", tmp_path / "dest", tmp_path / "sources")
    assert not (tmp_path / "dest" / "tyres.ssp").exists()
