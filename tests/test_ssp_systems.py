"""The shipped SSP systems (ssp/, assembled by crane_cosim.ssp_packages): schema
validity, portable bindings, the three engines agreeing (libcosim reading the
archives as written), load holding, luff tracking, load-moment limiter.

The FMUs are built into a temporary folder with build_fmu.py's registry, the
archives assembled from ssp/ there (figures in docs/ssp.md).
"""
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

import fmpy
from crane_cosim import ssp_packages
from crane_cosim.ssp import SSPError, open_package, plan_system, run_ssp

ROOT = Path(__file__).resolve().parents[1]
SCHEMAS = Path(fmpy.__file__).parent / "ssp" / "schema"
AGREEMENT = 1e-6          # of each signal's largest value: fmpy Jacobi vs Ecos vs libcosim
HOLD_DRIFT = 5e-5         # rad over 10 s, valve closed (docs/ssp.md)
TRACKING_ERROR = 0.01     # rad, max |reference - angle| on the luff profile (docs/ssp.md)
LIMITER_THRESHOLD = 0.05  # limiter.threshold_fraction of the tyres package's limiter set
SUPPORTS = [f"Crane.S{i}.{what}" for what in ("force", "lifted") for i in range(4)]


@pytest.fixture(scope="session")
def packages(project_build):
    # the session's build (tests/project_build.py): build_fmu.py writes every package
    built = {path.stem: path for path in project_build.glob("*.ssp")}
    assert sorted(built) == sorted(ssp_packages.SYSTEMS), built
    return built


def _schemas():
    return {ext: etree.XMLSchema(etree.parse(str(SCHEMAS / name))) for ext, name in
            ((".ssd", "SystemStructureDescription.xsd"), (".ssv", "SystemStructureParameterValues.xsd"),
             (".ssm", "SystemStructureParameterMapping.xsd"))}


def test_sources_and_archives_validate_against_ssp10_schemas(packages):
    schemas = _schemas()
    checked = 0
    for path in packages.values():
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            assert "SystemStructure.ssd" in names
            assert any(n.startswith("resources/") and n.endswith(".fmu") for n in names)
            for name in names:
                if Path(name).suffix in schemas:
                    schemas[Path(name).suffix].assertValid(etree.fromstring(archive.read(name)))
                    checked += 1
        for variant in [None] + open_package(path).variants():
            plan_system(open_package(path, variant))
    for source in sorted((ROOT / "ssp").rglob("*.ss?")):
        schemas[source.suffix].assertValid(etree.parse(str(source)))
        checked += 1
    assert checked >= 6 * len(packages)   # every ssd and ssv of archives and sources


SSD_NS = {"ssd": ssp_packages.SSD, "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
          "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}


def _ssd_files(packages):
    for path in packages.values():
        with zipfile.ZipFile(path) as archive:
            for name in archive.namelist():
                if name.endswith(".ssd"):
                    yield f"{path.stem}/{name}", etree.fromstring(archive.read(name)), archive


def test_every_component_binds_one_set_of_its_own_variable_names(packages):
    # portable bindings (SSP 1.0): bare FMU names, no prefix, no mapping, one set per component
    # (libcosim applies only a component's first binding; Ecos and libcosim read no .ssm)
    from fmpy import read_model_description
    for label, root, archive in _ssd_files(packages):
        assert root.find("ssd:System/ssd:ParameterBindings", SSD_NS) is None, label
        for component in root.iterfind("ssd:System/ssd:Elements/ssd:Component", SSD_NS):
            bindings = component.findall("ssd:ParameterBindings/ssd:ParameterBinding", SSD_NS)
            assert len(bindings) == 1, label
            assert bindings[0].get("prefix") is None and len(bindings[0]) == 0, label
            with archive.open(component.get("source")) as fmu, tempfile.TemporaryDirectory() as tmp:
                Path(tmp, "m.fmu").write_bytes(fmu.read())
                variables = {v.name: v for v in read_model_description(str(Path(tmp, "m.fmu"))).modelVariables}
            values = etree.fromstring(archive.read(bindings[0].get("source")))
            names = [p.get("name") for p in values.iter(f"{{{ssp_packages.SSV}}}Parameter")]
            assert names and all(variables[n].causality == "parameter" for n in names), label
            # one set name per package: Ecos applies sets by name (init(name))
            assert values.get("name") == label.split("/")[0], label


def test_ecos_and_libcosim_read_every_shipped_variant_as_written(packages):
    from crane_cosim.ssp.ecos_engine import ecos_reads_as_written
    from crane_cosim.ssp.libcosim_engine import libcosim_readable
    for system, path in packages.items():
        for variant in [None] + open_package(path).variants():
            plan = plan_system(open_package(path, variant))
            assert ecos_reads_as_written(plan) == system
            assert libcosim_readable(plan.structure) is None


def test_step_size_annotations_for_libcosim_and_omsimulator_agree(packages):
    for label, root, _ in _ssd_files(packages):
        osp = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']"
                        "/osp:Algorithm/osp:FixedStepAlgorithm", SSD_NS)
        oms = root.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/oms:Annotations"
                        "/oms:SimulationInformation/oms:FixedStepMaster", SSD_NS)
        assert osp is not None and oms is not None, label
        assert float(osp.get("baseStepSize")) == float(oms.get("stepSize")) > 0, label
        # libcosim's reader takes every child of osp:Algorithm as an algorithm: no attributes there
        assert not osp.getparent().attrib, label


def test_ad16_set_is_the_parameter_table():
    from truck_crane.parameters import PARAMETERS
    root = ssp_packages.ad16_parameter_set().getroot()
    values = {p.get("name"): float(p[0].get("value")) for p in root.iter(f"{{{ssp_packages.SSV}}}Parameter")}
    assert values == {n: float(p.value) for n, p in PARAMETERS.items()}


def _archive_set(package, name):
    with zipfile.ZipFile(package) as archive:
        root = etree.fromstring(archive.read(name))
    return {p.get("name"): float(p[0].get("value")) if p[0].get("value") not in ("true", "false")
            else p[0].get("value") == "true" for p in root.iter(f"{{{ssp_packages.SSV}}}Parameter")}


def test_crane_sets_carry_every_ad16_parameter_with_the_scenario_values(packages):
    from truck_crane.parameters import PARAMETERS
    for system in ssp_packages.SYSTEMS:
        carried = _archive_set(packages[system], "crane.ssv")
        source = _archive_set_file(ROOT / "ssp" / system / "crane.ssv")
        assert set(carried) == set(PARAMETERS)
        for name, parameter in PARAMETERS.items():
            assert carried[name] == source.get(name, float(parameter.value)), (system, name)


def _archive_set_file(path):
    root = etree.parse(str(path)).getroot()
    return {p.get("name"): float(p[0].get("value")) for p in root.iter(f"{{{ssp_packages.SSV}}}Parameter")}


def test_hydraulics_set_is_the_crane_static_force_and_pivot_geometry(packages):
    carried = _archive_set(packages["luff_hydraulics"], "hydraulics.ssv")
    crane = _archive_set_file(ROOT / "ssp" / "luff_hydraulics" / "crane.ssv")
    assert carried == ssp_packages.hydraulics_from_crane(crane)
    # the static luff force of the 3 t case at 50 deg (kinematic-mode reaction, measured
    # 188 kN), and a single-stage cylinder fits the crane's luff range: its closed length
    # is the stroke plus a dead length (piston, gland, eyes) of at least 0.3 m
    assert carried["cylinder.initial_force"] == pytest.approx(1.88e5, rel=0.01)
    assert carried["cylinder.retracted_length"] >= carried["cylinder.stroke"] + 0.3
    assert 2.0 < carried["cylinder.stroke"] < 3.0


ENGINES = ("fmpy", "ecos", "libcosim")
REALS = ["Crane.q[12]"] + [f"Crane.S{i}.force" for i in range(4)]
LIMITER = ["Controller.limiter.utilization", "Controller.limiter.active", "Controller.limiter.cutoff",
           "Controller.limiter.warning", "Controller.limiter.stability_trip"]
HYDRAULICS = [f"Hydraulics.{n}" for n in ("chamber.pressure_a", "chamber.pressure_b", "line.pressure_a",
                                            "pump.pressure", "pump.flow", "pump.power")]
CASES = [("luff_hydraulics", "hold", ["Crane.q[12]", "Hydraulics.cylinder.force"] + HYDRAULICS),
         ("luff_hydraulics", None, ["Crane.q[12]", "Controller.luff.angle_reference", "Hydraulics.valve.command"]
          + HYDRAULICS),
         ("load_limiter", None, REALS + LIMITER + SUPPORTS[4:]),
         ("load_limiter", "limiter_off", REALS + LIMITER + SUPPORTS[4:]),
         ("tyres", None, REALS + ["Controller.limiter.active"] + SUPPORTS[4:])]


def _recordable(engine, variables, plan):
    """libcosim's time series hold Real and Integer variables only."""
    if engine != "libcosim":
        return variables
    return [v for v in variables
            if plan.components[v.split(".")[0]].variables[v.split(".", 1)[1]].type in ("Real", "Integer")]


@pytest.fixture(scope="session")
def results(packages):
    # every package and variant over its default experiment, as written, in every engine
    out = {}
    for system, variant, variables in CASES:
        plan = plan_system(open_package(packages[system], variant))
        for engine in ENGINES:
            out[system, variant, engine] = run_ssp(packages[system], engine=engine, variant=variant,
                                                   variables=_recordable(engine, variables, plan),
                                                   progress=False)
    return out


@pytest.mark.parametrize("engine,reference_engine", [("ecos", "fmpy"), ("libcosim", "fmpy"), ("libcosim", "ecos")])
@pytest.mark.parametrize("system,variant", [(c[0], c[1]) for c in CASES])
def test_engines_agree(results, system, variant, engine, reference_engine):
    reference, other = results[system, variant, reference_engine], results[system, variant, engine]
    assert len(reference) == len(other)
    assert set(other.dtype.names) <= set(reference.dtype.names)
    for name in other.dtype.names:
        x, y = np.asarray(reference[name], float), np.asarray(other[name], float)
        scale = max(np.abs(x).max(), 1e-12)
        assert np.abs(x - y).max() <= AGREEMENT * scale, name


def test_hydraulics_hold_the_boom_with_the_valve_closed(results):
    r = results["luff_hydraulics", "hold", "fmpy"]
    angle = r["Crane.q[12]"]
    assert np.abs(angle - angle[0]).max() < HOLD_DRIFT


def test_luff_follows_the_profile(results):
    r = results["luff_hydraulics", None, "fmpy"]
    error = r["Controller.luff.angle_reference"] - r["Crane.q[12]"]
    assert np.abs(error).max() < TRACKING_ERROR
    assert r["Crane.q[12]"][-1] - r["Crane.q[12]"][0] == pytest.approx(np.radians(5.0), abs=TRACKING_ERROR)


def _hydraulics_default(name):
    from crane_fmi.tables.luff_hydraulics import TABLE
    return TABLE[name].start


def test_the_crane_damps_the_cylinder_with_the_coupling_impedance(packages):
    # coupling.force adds coupling.impedance x velocity; the crane takes it off again with
    # luff.cylinder_damping inside its step: the two must be the same number
    crane = _archive_set(packages["luff_hydraulics"], "crane.ssv")
    assert crane["luff.cylinder_damping"] == _hydraulics_default("coupling.impedance")
    for name in ("SystemStructure.ssd", "hold.ssd"):
        with zipfile.ZipFile(packages["luff_hydraulics"]) as archive:
            root = etree.fromstring(archive.read(name))
        (force,) = [c for c in root.iter(f"{{{ssp_packages.SSD}}}Connection") if c.get("endConnector")
                    == "luff.cylinder_force"]
        assert (force.get("startElement"), force.get("startConnector")) == ("Hydraulics", "coupling.force")


def _physical(r):
    vapour = _hydraulics_default("oil.vapour_pressure") - _hydraulics_default("ambient.pressure")
    relief = _hydraulics_default("relief.pressure")
    for name in HYDRAULICS[:4]:
        p = np.asarray(r[name], float)
        assert np.all((p > vapour) & (p < relief)), (name, p.min(), p.max())
    assert np.asarray(r["Hydraulics.pump.flow"], float).max() <= _hydraulics_default("pump.max_flow")


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("variant", [None, "hold"])
def test_luff_hydraulics_stays_physical_at_its_default_step(results, engine, variant):
    # the default experiment, 10 ms, Jacobi in every engine: every pressure between the
    # vapour pressure and the relief setting, the pump within its flow
    _physical(results["luff_hydraulics", variant, engine])


def test_luff_hydraulics_with_gauss_seidel_at_the_default_step(packages, results):
    r = run_ssp(packages["luff_hydraulics"], master="gauss-seidel", variables=CASES[1][2], progress=False)
    _physical(r)
    error = r["Controller.luff.angle_reference"] - r["Crane.q[12]"]
    assert np.abs(error).max() < TRACKING_ERROR
    jacobi = results["luff_hydraulics", None, "fmpy"]
    assert np.abs(r["Crane.q[12]"] - jacobi["Crane.q[12]"]).max() < 2e-3


@pytest.mark.parametrize("engine", ENGINES)
def test_the_first_valve_command_sees_the_initialized_luff_angle(results, engine):
    # the PI output at t = 0 is Kp (reference - angle) = 0: the crane starts on its
    # reference. Before, the controller's start-time update saw the crane's q[12] of
    # initialization mode (0 rad) and the hydraulics got a full valve opening (1.0) for
    # the first step in every engine
    r = results["luff_hydraulics", None, engine]
    assert r["Crane.q[12]"][0] == pytest.approx(r["Controller.luff.angle_reference"][0], abs=1e-12)
    assert abs(r["Hydraulics.valve.command"][0]) < 1e-9


def _min_support_fraction(r):
    """min over time of min(S0..S3) / (sum S / 4), from the crane's support loads."""
    s = np.array([r[f"Crane.S{i}.force"] for i in range(4)], float)
    return float((s.min(axis=0) / (s.sum(axis=0) / 4.0)).min())


def _lifted(r):
    return bool(np.any([np.asarray(r[f"Crane.S{i}.lifted"], float) > 0.5 for i in range(4)]))


def test_limiter_on_keeps_the_supports_down(results):
    # tyres: the stability guard (the package connects no rope force); measured (docs/ssp.md):
    # min fraction 0.119, boom stopped at 1.219 rad
    r = results["tyres", None, "fmpy"]
    assert np.asarray(r["Controller.limiter.active"], float).max() > 0.5, "the limiter never tripped"
    assert _min_support_fraction(r) > LIMITER_THRESHOLD
    assert not _lifted(r)
    assert r["Crane.q[12]"][-1] > 1.2   # stopped well above the profile's 1.08 rad


def test_rated_capacity_limiter_cuts_off_before_a_support_lifts(results):
    # measured (docs/ssp.md): warning at 21.16 s, cut-off at 28.52 s (u = 1), the boom
    # stopped at 1.0709 rad, least support fraction 0.038; the stability guard (trip level
    # 0.02) stays clear
    r = results["load_limiter", None, "fmpy"]
    flag = {n: np.asarray(r[f"Controller.limiter.{n}"], float) > 0.5 for n in ("warning", "cutoff", "stability_trip")}
    assert flag["warning"].any() and flag["cutoff"].any()
    assert r["time"][flag["warning"].argmax()] < r["time"][flag["cutoff"].argmax()]
    assert r["Controller.limiter.utilization"][flag["cutoff"].argmax()] == pytest.approx(1.0, abs=0.01)
    assert not flag["stability_trip"].any() and not _lifted(r)
    assert _min_support_fraction(r) > 0.02
    assert r["Crane.q[12]"][-1] > 1.025 + 0.03   # stopped well above the profile's 1.025 rad


def test_limiter_off_lets_a_support_lift_off(results):
    # measured: the front-left support S0 lifts at 35.97 s, where the utilization passes
    # 1.13, and the crane stands on three supports to the end (45 s)
    r = results["load_limiter", "limiter_off", "fmpy"]
    assert _lifted(r)
    assert _min_support_fraction(r) == pytest.approx(0.0, abs=1e-9)
    assert r["Crane.q[12]"][-1] == pytest.approx(1.025, abs=1e-3)
    assert r["Controller.limiter.utilization"][-1] > 1.1


def _refusing_package(packages, tmp_path):
    """tyres with 39 t: no static equilibrium, the crane logs why and refuses every step."""
    directory = tmp_path / "refusing"
    with zipfile.ZipFile(packages["tyres"]) as archive:
        archive.extractall(directory)
    crane = directory / "crane.ssv"
    tree = etree.parse(str(crane))
    for parameter in tree.iter(f"{{{ssp_packages.SSV}}}Parameter"):
        if parameter.get("name") == "load.mass":
            parameter[0].set("value", "39000.0")
    tree.write(str(crane))
    return directory


def _plain_force_coupling(packages, tmp_path):
    """luff_hydraulics with the plain force coupling: the hydraulics' cylinder.force to the
    crane, whose cylinder damper is taken out (luff.cylinder_damping = 0)."""
    directory = tmp_path / "plain"
    with zipfile.ZipFile(packages["luff_hydraulics"]) as archive:
        archive.extractall(directory)
    for ssd in directory.glob("*.ssd"):
        ssd.write_text(ssd.read_text().replace('"coupling.force"', '"cylinder.force"'))
    crane = directory / "crane.ssv"
    tree = etree.parse(str(crane))
    for parameter in tree.iter(f"{{{ssp_packages.SSV}}}Parameter"):
        if parameter.get("name") == "luff.cylinder_damping":
            parameter[0].set("value", "0.0")
    tree.write(str(crane))
    return directory


def _run_cli(package, engine, output, *options):
    return subprocess.run([sys.executable, "-m", "crane_cosim.ssp", "run", str(package), "--engine", engine,
                           "-o", str(output), "--no-progress", *options], capture_output=True, text=True,
                          timeout=300, cwd=output.parent)


def _one_error_line(done):
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    return lines[0]


@pytest.mark.parametrize("engine", ENGINES)
def test_a_refusing_fmu_fails_the_run_in_every_engine_with_its_own_message(packages, tmp_path, engine):
    output = tmp_path / f"{engine}.csv"
    line = _one_error_line(_run_cli(_refusing_package(packages, tmp_path), engine, output))
    assert "initialization failed" in line and "no static equilibrium" in line, line
    rows = output.read_text().splitlines()
    assert len(rows) == 2 and rows[1].startswith("0.0,")   # header and the row at t = 0, kept


@pytest.mark.parametrize("engine", ENGINES)
def test_a_crane_tipping_mid_run_fails_every_engine_and_keeps_the_rows(packages, tmp_path, engine):
    # with the plain force coupling the valve-cylinder loop is unstable at a 10 ms
    # communication step (docs/ssp.md): the crane tips over, logs it and refuses the step
    # from then on
    output = tmp_path / f"{engine}.csv"
    line = _one_error_line(_run_cli(_plain_force_coupling(packages, tmp_path), engine, output, "--step", "0.01"))
    assert "tipped over" in line, line
    refused_from = float(re.search(r"t=([0-9.]+) s", line).group(1))   # the step the FMU refused
    assert 0.0 < refused_from < 3.0, line
    rows = output.read_text().splitlines()[1:]
    assert float(rows[-1].split(",")[0]) == pytest.approx(refused_from)
    assert len(rows) == round(refused_from / 0.01) + 1   # every row up to the refused step, kept


def test_a_source_folder_run_says_how_to_build_the_package():
    done = subprocess.run([sys.executable, "-m", "crane_cosim.ssp", "run", str(ROOT / "ssp" / "luff_hydraulics"),
                           "--no-progress"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1
    assert f"`{ssp_packages.BUILD_COMMAND}`" in done.stderr and "dist/luff_hydraulics.ssp" in done.stderr


def test_libcosim_unresolved_parameters_fail_the_run(packages, tmp_path):
    # a name libcosim cannot resolve is only a warning in its log; the engine counts them
    from crane_cosim.ssp.libcosim_engine import LibcosimEngine
    directory = tmp_path / "typo"
    with zipfile.ZipFile(packages["tyres"]) as archive:
        archive.extractall(directory)
    plan = plan_system(open_package(directory))
    controller = directory / "controller.ssv"
    controller.write_text(controller.read_text().replace('name="luff.kp"', 'name="luff.kpp"'))
    with pytest.raises(SSPError, match=r"libcosim left 1 parameter\(s\) unresolved.*luff.kpp"):
        LibcosimEngine(plan, ["Crane.q[12]"], 0.01, directory)


def _doc_table(after):
    """Rows (lists of cells) of the first markdown table after the line starting with ``after``."""
    lines = (ROOT / "docs" / "ssp.md").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(after))
    rows = []
    for line in lines[start + 1:]:
        if line.startswith("|"):
            rows.append([cell.strip().strip("`") for cell in line.strip("|").split("|")])
        elif rows:
            break
    return rows[2:]   # without header and rule


def _stated(text, carried):
    """The value as docs/ssp.md writes it: to its last written digit."""
    if text in ("true", "false"):
        return carried is (text == "true")
    decimals = len(text.split(".")[1]) if "." in text else 0
    return round(float(carried), decimals) == float(text)


def test_docs_state_what_the_packages_carry(packages):
    overview = _doc_table("Three SSP 1.0 packages")
    assert sorted(row[0] for row in overview) == sorted(ssp_packages.SYSTEMS)
    for system, _, variants, step, stop in overview:
        structure = open_package(packages[system])
        assert structure.variants() == [v for v in variants.split(", ") if v]
        assert structure.default_experiment.step_size == float(step.split()[0])
        assert structure.default_experiment.stop_time == float(stop.split()[0])
    rows = _doc_table("Every component binds exactly one parameter set")
    assert len(rows) >= 15
    for system, file_name, name, value, unit in rows:
        with zipfile.ZipFile(packages[system]) as archive:
            root = etree.fromstring(archive.read(file_name))
        entry = next(p for p in root.iter(f"{{{ssp_packages.SSV}}}Parameter") if p.get("name") == name)
        text = entry[0].get("value")
        carried = text == "true" if text in ("true", "false") else float(text)
        assert _stated(value, carried), (system, file_name, name, value, text)
        assert (entry[0].get("unit") or "") == unit, (system, name)
