"""SSP runner numerics: closed-form and discrete references, Ecos agreement, parameters, units."""

import sys
from pathlib import Path

import numpy as np
import pytest
from lxml import etree
from numpy.testing import assert_allclose
from scipy.linalg import expm

import fmpy
from crane_cosim.ssp import SSPError, open_package, plan_system, run_ssp
from crane_cosim.ssp.ecos_engine import ecos_ready_ssd

sys.path.insert(0, str(Path(__file__).parent / "ssp_fixtures"))
import ssp_packages  # noqa: E402

PLANT = dict(mass=2.0, stiffness=8.0, damping=0.5, position_start=1.0)
CONTROLLER = dict(gain_position=4.0, gain_velocity=1.5, target=0.2)
SCHEMAS = Path(fmpy.__file__).parent / "ssp" / "schema"


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return ssp_packages.fixture_fmus_once(tmp_path_factory.mktemp)


@pytest.fixture(scope="session")
def package(fmus, tmp_path_factory):
    return ssp_packages.write_package(ssp_packages.default_spec(), fmus,
                                      tmp_path_factory.mktemp("pkg") / "closed_loop.ssp")


def closed_loop_matrices(mass, stiffness, damping, gain_position, gain_velocity, target):
    """Continuous closed loop z' = A z + b with z = (position, velocity)."""
    A = np.array([[0.0, 1.0], [-(stiffness + gain_position) / mass, -(damping + gain_velocity) / mass]])
    b = np.array([0.0, gain_position * target / mass])
    return A, b


def closed_form_position(times, plant=PLANT, controller=CONTROLLER):
    A, b = closed_loop_matrices(plant["mass"], plant["stiffness"], plant["damping"], **controller)
    steady = -np.linalg.solve(A, b)
    start = np.array([plant["position_start"], 0.0])
    return np.array([(expm(A * t) @ (start - steady) + steady)[0] for t in times])


def jacobi_recurrence(n_steps, step):
    """The Jacobi scheme of the runner/Ecos, written out: the plant integrates
    exactly (zero-order hold) with the force the controller computed one
    exchange earlier: F_0 = F_1 = f(z_0), F_k = f(z_{k-1})."""
    m, k, c = PLANT["mass"], PLANT["stiffness"], PLANT["damping"]
    augmented = np.zeros((3, 3))
    augmented[0, 1] = 1.0
    augmented[1] = [-k / m, -c / m, 1.0 / m]
    transition = expm(augmented * step)

    def force(z):
        return -(CONTROLLER["gain_position"] * (z[0] - CONTROLLER["target"]) + CONTROLLER["gain_velocity"] * z[1])

    states = [np.array([PLANT["position_start"], 0.0])]
    for index in range(n_steps):
        applied = force(states[max(index - 1, 0)])
        states.append(transition[:2, :2] @ states[-1] + transition[:2, 2] * applied)
    return np.array(states)


def test_generated_files_and_ecos_copy_validate_against_ssp10_schemas(fmus, tmp_path):
    spec = ssp_packages.default_spec()
    spec["mapping_files"] = {"plant.ssm": [("mass_g", "mass", ("linear", 0.001, 0.0))]}
    spec["components"][0]["bindings"] = [{"ssv": "plant.ssv", "ssm": "plant.ssm"}]
    directory = ssp_packages.write_package(spec, fmus, tmp_path / "unpacked", archive=False)
    ssd_schema = etree.XMLSchema(etree.parse(str(SCHEMAS / "SystemStructureDescription.xsd")))
    ssv_schema = etree.XMLSchema(etree.parse(str(SCHEMAS / "SystemStructureParameterValues.xsd")))
    ssm_schema = etree.XMLSchema(etree.parse(str(SCHEMAS / "SystemStructureParameterMapping.xsd")))
    ssd_schema.assertValid(etree.parse(str(directory / "SystemStructure.ssd")))
    ssv_schema.assertValid(etree.parse(str(directory / "plant.ssv")))
    ssm_schema.assertValid(etree.parse(str(directory / "plant.ssm")))
    plan = plan_system(open_package(ssp_packages.write_package(ssp_packages.default_spec(), fmus,
                                                                tmp_path / "plain.ssp")))
    ssd_schema.assertValid(ecos_ready_ssd(plan))


def test_jacobi_matches_discrete_recurrence_exactly(package):
    result = run_ssp(package, step=0.01, progress=False)
    expected = jacobi_recurrence(len(result) - 1, 0.01)
    assert_allclose(result["Plant.position"], expected[:, 0], rtol=0, atol=1e-12)
    assert_allclose(result["Plant.velocity"], expected[:, 1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("master, coefficient", [("jacobi", 1.45), ("gauss-seidel", 0.48)])
def test_coupling_error_is_first_order_in_step(package, master, coefficient):
    errors = []
    for step in (0.02, 0.01, 0.005):
        result = run_ssp(package, step=step, master=master, progress=False)
        assert_allclose(result["time"], np.arange(len(result)) * step, rtol=0, atol=0)
        errors.append(np.max(np.abs(result["Plant.position"] - closed_form_position(result["time"]))))
    errors = np.array(errors)
    assert np.all(errors / np.array([0.02, 0.01, 0.005]) < 1.2 * coefficient)
    assert_allclose(errors[:-1] / errors[1:], 2.0, rtol=0.08)


def test_gauss_seidel_steps_components_in_ssd_order(package):
    jacobi = run_ssp(package, master="jacobi", progress=False)
    gauss_seidel = run_ssp(package, master="gauss-seidel", progress=False)
    # Plant (listed first) steps first; the controller then sees its new outputs,
    # so the force reaching the plant is the controller's force of the same step.
    assert_allclose(gauss_seidel["Plant.force"], gauss_seidel["Controller.force"], rtol=0, atol=1e-14)
    assert_allclose(jacobi["Plant.force"][1:], jacobi["Controller.force"][:-1], rtol=0, atol=1e-14)


def test_integer_and_boolean_connections(package):
    result = run_ssp(package, progress=False)
    assert result["Controller.plant_steps"].dtype == np.int64
    assert list(result["Controller.plant_steps"][:4]) == [0, 1, 2, 3]
    assert np.array_equal(result["Controller.plant_moving_forward"], result["Plant.velocity"] > 0)
    extra = run_ssp(package, variables=["Controller.steps_seen", "Controller.forward_seen"], progress=False)
    assert np.array_equal(extra["Controller.steps_seen"], extra["Plant.step_count"])


def test_ecos_engine_agrees_with_fmpy_jacobi(package, tmp_path):
    fmpy_result = run_ssp(package, engine="fmpy", master="jacobi", output=tmp_path / "fmpy.csv", progress=False)
    ecos_result = run_ssp(package, engine="ecos", output=tmp_path / "ecos.csv", progress=False)
    assert fmpy_result.dtype == ecos_result.dtype
    for name in fmpy_result.dtype.names:
        assert_allclose(ecos_result[name].astype(float), fmpy_result[name].astype(float),
                        rtol=1e-6, atol=1e-9, err_msg=name)
    header = (tmp_path / "fmpy.csv").read_text().splitlines()[0]
    assert header == (tmp_path / "ecos.csv").read_text().splitlines()[0]


def test_parameter_sets_select_and_override(fmus, tmp_path):
    spec = ssp_packages.default_spec()
    spec["parameter_files"]["heavy.ssv"] = ("heavy", [("mass", "Real", 5.0, "kg")])
    spec["components"][0]["bindings"].append({"ssv": "heavy.ssv"})
    both = ssp_packages.write_package(spec, fmus, tmp_path / "both.ssp")
    reference = ssp_packages.default_spec()
    reference["parameter_files"]["plant.ssv"][1][0] = ("mass", "Real", 5.0, "kg")
    heavy_direct = ssp_packages.write_package(reference, fmus, tmp_path / "heavy_direct.ssp")
    nominal = ssp_packages.write_package(ssp_packages.default_spec(), fmus, tmp_path / "nominal.ssp")

    all_bindings = run_ssp(both, progress=False)
    assert_allclose(all_bindings["Plant.position"], run_ssp(heavy_direct, progress=False)["Plant.position"],
                    rtol=0, atol=1e-14)
    only_nominal = run_ssp(both, parameter_set="nominal", progress=False)
    assert_allclose(only_nominal["Plant.position"], run_ssp(nominal, progress=False)["Plant.position"],
                    rtol=0, atol=1e-14)
    assert np.max(np.abs(all_bindings["Plant.position"] - only_nominal["Plant.position"])) > 0.1
    ecos = run_ssp(both, engine="ecos", progress=False)
    assert_allclose(ecos["Plant.position"], all_bindings["Plant.position"], rtol=1e-6, atol=1e-9)


def test_parameter_mapping_with_factor_and_offset(fmus, tmp_path):
    spec = ssp_packages.default_spec()
    spec["parameter_files"]["plant.ssv"] = ("nominal", [
        ("mass_g", "Real", 2000.0, "g"), ("spring", "Real", 8.0, "N/m"), ("damping", "Real", 0.5, "N.s/m"),
        ("position_from_rest", "Real", 0.8, "m")])
    spec["mapping_files"]["plant.ssm"] = [("mass_g", "mass", ("linear", 0.001, 0.0)),
                                          ("spring", "stiffness", None),
                                          ("position_from_rest", "position_start", ("linear", 1.0, 0.2))]
    spec["components"][0]["bindings"] = [{"ssv": "plant.ssv", "ssm": "plant.ssm"}]
    mapped = ssp_packages.write_package(spec, fmus, tmp_path / "mapped.ssp")
    nominal = ssp_packages.write_package(ssp_packages.default_spec(), fmus, tmp_path / "nominal.ssp")
    expected = run_ssp(nominal, progress=False)["Plant.position"]
    assert_allclose(run_ssp(mapped, progress=False)["Plant.position"], expected, rtol=0, atol=1e-12)
    assert_allclose(run_ssp(mapped, engine="ecos", progress=False)["Plant.position"], expected,
                    rtol=1e-6, atol=1e-9)

    spec["mapping_files"]["plant.ssm"][0] = ("mass_g", "mass", ("linear", 0.002, 0.0))
    doubled = run_ssp(ssp_packages.write_package(spec, fmus, tmp_path / "doubled.ssp"), progress=False)
    assert doubled["Plant.position"][0] == pytest.approx(1.0)
    heavier = ssp_packages.default_spec()
    heavier["parameter_files"]["plant.ssv"][1][0] = ("mass", "Real", 4.0, "kg")
    assert_allclose(doubled["Plant.position"],
                    run_ssp(ssp_packages.write_package(heavier, fmus, tmp_path / "m4.ssp"),
                            progress=False)["Plant.position"], rtol=0, atol=1e-12)


@pytest.mark.parametrize("transformation", [("unit", "mm"), ("linear", 1000.0, 0.0)])
def test_unit_conversion_on_a_connection(fmus, tmp_path, transformation):
    spec = ssp_packages.default_spec()
    spec["parameter_files"]["controller.ssv"][1][2] = ("target", "Real", 0.0, "m")
    spec["connections"].append(("Plant", "position", "Controller", "target_shift", transformation))
    result = run_ssp(ssp_packages.write_package(spec, fmus, tmp_path / "shift.ssp"), progress=False)
    assert_allclose(result["Controller.target_shift"], 1000.0 * result["Plant.position"], rtol=1e-14)
    # The shift cancels the position error: only damping acts, the force is -kd * v.
    assert_allclose(result["Controller.force"], -CONTROLLER["gain_velocity"] * result["Controller.velocity"],
                    rtol=0, atol=1e-12)
    ecos = run_ssp(ssp_packages.write_package(spec, fmus, tmp_path / "shift_ecos.ssp"), engine="ecos",
                   progress=False)
    assert_allclose(ecos["Controller.target_shift"], result["Controller.target_shift"], rtol=1e-6)


HAND_WRITTEN_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="prefixed">
  <ssd:System name="prefixed">
    <ssd:ParameterBindings>
      <!-- one set written for a plant, with bare names, applied at system level -->
      <ssd:ParameterBinding source="plant.ssv" prefix="Plant."/>
      <ssd:ParameterBinding source="controller.ssv" prefix="Controller."/>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="Plant" source="resources/SspPlant.fmu">
        <ssd:Connectors>
          <ssd:Connector name="force" kind="input"><ssc:Real unit="N"/></ssd:Connector>
          <ssd:Connector name="position" kind="output"><ssc:Real unit="m"/></ssd:Connector>
          <ssd:Connector name="velocity" kind="output"><ssc:Real unit="m/s"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="Controller" source="resources/SspController.fmu">
        <ssd:Connectors>
          <ssd:Connector name="position" kind="input"><ssc:Real unit="m"/></ssd:Connector>
          <ssd:Connector name="velocity" kind="input"><ssc:Real unit="m/s"/></ssd:Connector>
          <ssd:Connector name="force" kind="output"><ssc:Real unit="N"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="Plant" startConnector="position" endElement="Controller" endConnector="position"/>
      <ssd:Connection startElement="Plant" startConnector="velocity" endElement="Controller" endConnector="velocity"/>
      <ssd:Connection startElement="Controller" startConnector="force" endElement="Plant" endConnector="force"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="4.0">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.01"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
HAND_WRITTEN_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{name}">
  <ssv:Parameters>
{parameters}
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def _hand_written_ssv(name, values, units):
    lines = "\n".join(f'    <ssv:Parameter name="{key}"><ssv:Real value="{value!r}" unit="{units[key]}"/></ssv:Parameter>'
                      for key, value in values.items())
    return HAND_WRITTEN_SSV.format(name=name, parameters=lines)


def test_system_level_binding_prepends_its_prefix_to_the_bare_names(fmus, tmp_path):
    # SSP 1.0: "the specified prefix is prepended to all names in the parameter source prior to
    # processing the normal name resolution": plant.ssv holds bare names, bound at system level
    # with prefix "Plant." they parameterize Plant.mass, Plant.stiffness, ...
    directory = tmp_path / "prefixed"
    (directory / "resources").mkdir(parents=True)
    for model, fmu in fmus.items():
        (directory / "resources" / f"{model}.fmu").write_bytes(fmu.read_bytes())
    (directory / "SystemStructure.ssd").write_text(HAND_WRITTEN_SSD)
    plant = dict(PLANT, velocity_start=0.0)
    units = {"mass": "kg", "stiffness": "N/m", "damping": "N.s/m", "position_start": "m", "velocity_start": "m/s",
             "gain_position": "N/m", "gain_velocity": "N.s/m", "target": "m"}
    (directory / "plant.ssv").write_text(_hand_written_ssv("plant", plant, units))
    (directory / "controller.ssv").write_text(_hand_written_ssv("controller", CONTROLLER, units))
    ssd_schema = etree.XMLSchema(etree.parse(str(SCHEMAS / "SystemStructureDescription.xsd")))
    ssd_schema.assertValid(etree.parse(str(directory / "SystemStructure.ssd")))
    plan = plan_system(open_package(directory))
    assert {p.variable: p.value for p in plan.components["Plant"].parameters} == plant
    assert {p.variable: p.value for p in plan.components["Controller"].parameters} == CONTROLLER
    result = run_ssp(directory, progress=False)
    expected = jacobi_recurrence(len(result) - 1, 0.01)
    assert_allclose(result["Plant.position"], expected[:, 0], rtol=0, atol=1e-12)
    # the same sets bound per component, bare names, no prefix: the same run bit for bit
    per_component = ssp_packages.write_package(ssp_packages.default_spec(), fmus, tmp_path / "bare.ssp")
    assert np.array_equal(run_ssp(per_component, progress=False)["Plant.position"], result["Plant.position"])


def test_a_binding_prefix_is_prepended_never_stripped(fmus, tmp_path):
    # the reading the shipped packages used to rely on (prefix "Plant." stripped from
    # "Plant.mass" in a component's own binding) is an error: "Plant.Plant.mass" is no variable
    spec = ssp_packages.default_spec()
    spec["parameter_files"]["plant.ssv"] = ("nominal", [("Plant.mass", "Real", 2.0, "kg")])
    spec["components"][0]["bindings"] = [{"ssv": "plant.ssv", "prefix": "Plant."}]
    with pytest.raises(SSPError, match="unknown variable 'Plant.Plant.mass'"):
        plan_system(open_package(ssp_packages.write_package(spec, fmus, tmp_path / "reversed.ssp")))
    # a component-level prefix is prepended too: prefix "position_" + "start" -> position_start
    spec["parameter_files"]["plant.ssv"] = ("nominal", [("start", "Real", 0.7, "m")])
    spec["components"][0]["bindings"] = [{"ssv": "plant.ssv", "prefix": "position_"}]
    result = run_ssp(ssp_packages.write_package(spec, fmus, tmp_path / "component_prefix.ssp"), progress=False)
    assert result["Plant.position"][0] == 0.7


def test_system_binding_takes_precedence_and_maps_prefixed_names(fmus, tmp_path):
    spec = ssp_packages.default_spec()
    # system level: "Plant." + "mass_g" = "Plant.mass_g", mapped to "Plant.mass" in kg
    spec["parameter_files"]["heavy.ssv"] = ("heavy", [("mass_g", "Real", 5000.0, "g")])
    spec["mapping_files"]["heavy.ssm"] = [("Plant.mass_g", "Plant.mass", ("linear", 0.001, 0.0))]
    spec["system_bindings"] = [{"ssv": "heavy.ssv", "prefix": "Plant.", "ssm": "heavy.ssm"}]
    heavy = run_ssp(ssp_packages.write_package(spec, fmus, tmp_path / "system.ssp"), progress=False)
    direct = ssp_packages.default_spec()
    direct["parameter_files"]["plant.ssv"][1][0] = ("mass", "Real", 5.0, "kg")
    expected = run_ssp(ssp_packages.write_package(direct, fmus, tmp_path / "direct.ssp"), progress=False)
    assert_allclose(heavy["Plant.position"], expected["Plant.position"], rtol=0, atol=1e-14)
    spec["system_bindings"][0]["prefix"] = "Pump."
    spec["mapping_files"]["heavy.ssm"] = []
    with pytest.raises(SSPError, match="'Pump.mass_g' names no component variable"):
        plan_system(open_package(ssp_packages.write_package(spec, fmus, tmp_path / "unknown.ssp")))
