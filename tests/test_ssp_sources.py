"""A package runs only files inside itself (issue 23 item 11).

Before: a component whose ``source`` was an absolute path, or climbed out with ``../``,
or reached out through a symbolic link, ran that FMU from outside the package in every
engine (exit 0, not a word). Now every engine path refuses it, before any engine is
handed the package, with one line naming the source (exit 2). The FMU is
tests/ssp_probe_fmu.c; no engine starts, so these tests take well under a second each.
"""
import os
import shutil

import pytest
from lxml import etree

from crane_cosim.ssp import SSPError, main_ssp, open_package
from crane_cosim.ssp.runner import ENGINES
from ssp_probe_fmu import SSD, build_probe, parameter_set, probe_ssd, write_archive


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory):
    return build_probe(tmp_path_factory.mktemp("probe"))


def _outside(tmp_path, probe_fmu):
    """A Probe.fmu (and a parameter set) beside the package folder, outside it."""
    outside = tmp_path / "elsewhere"
    outside.mkdir(exist_ok=True)
    shutil.copy(probe_fmu, outside / "Probe.fmu")
    (outside / "set.ssv").write_bytes(parameter_set("probe", {"gain": 2.0}))
    return outside


def _package(folder, probe_fmu, ssd: bytes):
    """A package folder with its own resources/Probe.fmu and the given SystemStructure.ssd."""
    (folder / "resources").mkdir(parents=True)
    shutil.copy(probe_fmu, folder / "resources" / "Probe.fmu")
    (folder / "SystemStructure.ssd").write_bytes(ssd)
    return folder


def _run(package, engine, tmp_path, capsys):
    output = tmp_path / f"out_{engine}.csv"
    code = main_ssp(["run", str(package), "--engine", engine, "--no-progress", "-o", str(output)])
    captured = capsys.readouterr()
    return code, captured.err.strip().splitlines(), output


SOURCES = {
    "absolute path": lambda outside: str(outside / "Probe.fmu"),
    "climbs out": lambda outside: "../elsewhere/Probe.fmu",
    "climbs out after a folder": lambda outside: "resources/../../elsewhere/Probe.fmu",
    "percent-encoded climb": lambda outside: "%2e%2e/elsewhere/Probe.fmu",
    "file URI": lambda outside: (outside / "Probe.fmu").as_uri(),
    "http URI": lambda outside: "http://example.org/Probe.fmu",
    "network path": lambda outside: "//example.org/Probe.fmu",
}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("form", SOURCES)
def test_a_component_source_outside_the_package_is_refused_by_every_engine(form, engine, probe_fmu, tmp_path,
                                                                           capsys):
    source = SOURCES[form](_outside(tmp_path, probe_fmu))
    package = _package(tmp_path / "package", probe_fmu, probe_ssd(source=source))
    code, lines, output = _run(package, engine, tmp_path, capsys)
    assert code == 2, lines
    assert len(lines) == 1 and lines[0].startswith("error: component 'Probe': source ")
    assert repr(source) in lines[0] and "is not inside the package" in lines[0]
    assert not output.exists()


@pytest.mark.parametrize("engine", ENGINES)
def test_a_symbolic_link_out_of_the_package_is_refused(engine, probe_fmu, tmp_path, capsys):
    outside = _outside(tmp_path, probe_fmu)
    package = tmp_path / "package"
    (package / "resources").mkdir(parents=True)
    os.symlink(outside / "Probe.fmu", package / "resources" / "Probe.fmu")
    (package / "SystemStructure.ssd").write_bytes(probe_ssd())
    code, lines, output = _run(package, engine, tmp_path, capsys)
    assert code == 2 and len(lines) == 1, lines
    assert "source 'resources/Probe.fmu' is not inside the package" in lines[0]
    assert str(outside / "Probe.fmu") in lines[0] and not output.exists()


@pytest.mark.parametrize("engine", ENGINES)
def test_an_archive_whose_source_climbs_out_of_its_extraction_folder_is_refused(engine, probe_fmu, tmp_path,
                                                                                capsys):
    # the archive is extracted into a temporary folder: ../ would be next to that folder
    package = write_archive(tmp_path / "probe.ssp", {"SystemStructure.ssd": probe_ssd(source="../Probe.fmu")},
                            {"resources/Probe.fmu": probe_fmu})
    code, lines, _ = _run(package, engine, tmp_path, capsys)
    assert code == 2 and lines == ["error: component 'Probe': source '../Probe.fmu' is not inside the package "
                                   "(it climbs out with '..')"]


def test_parameter_sets_and_mappings_outside_the_package_are_refused(probe_fmu, tmp_path):
    _outside(tmp_path, probe_fmu)
    package = _package(tmp_path / "package", probe_fmu, probe_ssd(binding="../elsewhere/set.ssv"))
    with pytest.raises(SSPError, match=r"^component 'Probe' ParameterBinding: source '\.\./elsewhere/set\.ssv' "
                                       r"is not inside the package \(it climbs out with '\.\.'\)$"):
        open_package(package)
    root = etree.fromstring(probe_ssd(binding="set.ssv"))
    binding = root.find(f".//{{{SSD}}}ParameterBinding")
    etree.SubElement(binding, f"{{{SSD}}}ParameterMapping", source="/etc/passwd")
    (package / "SystemStructure.ssd").write_bytes(etree.tostring(root))
    (package / "set.ssv").write_bytes(parameter_set("probe", {"gain": 2.0}))
    with pytest.raises(SSPError, match=r"ParameterMapping: source '/etc/passwd' is not inside the package "
                                       r"\(an absolute path"):
        open_package(package)


def test_a_path_that_stays_inside_is_still_read(probe_fmu, tmp_path):
    package = _package(tmp_path / "package", probe_fmu, probe_ssd(source="./resources/../resources/Probe.fmu"))
    structure = open_package(package)
    assert structure.components["Probe"].fmu_path.resolve() == (package / "resources" / "Probe.fmu").resolve()
    assert main_ssp(["check", str(package)]) == 0


@pytest.mark.parametrize("form", ["absolute path", "climbs out", "percent-encoded climb", "file URI"])
def test_the_ecos_command_refuses_a_package_naming_a_file_outside_it(form, probe_fmu, tmp_path, capsys):
    # crane_fmi.ecos_command hands the package to the ecos program without the runner's reader
    from crane_fmi.ecos_command import main

    source = SOURCES[form](_outside(tmp_path, probe_fmu))
    package = _package(tmp_path / "package", probe_fmu, probe_ssd(source=source))
    archive = write_archive(tmp_path / "probe.ssp", {"SystemStructure.ssd": probe_ssd(source=source)},
                            {"resources/Probe.fmu": probe_fmu})
    for path in (package, archive):
        assert main([str(path)]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.startswith(f"error: {path.name}: source {source!r} is not inside the package (")
    inside = _package(tmp_path / "inside", probe_fmu, probe_ssd())
    assert main([str(inside)]) == 0 and "--path" in capsys.readouterr().out
