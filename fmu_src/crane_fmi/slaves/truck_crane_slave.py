"""pythonfmu slave of the TruckCrane FMU (thin adapter over truck_crane.simulator.CraneSimulator)."""
import os as _os

from crane_fmi.pythonfmu_compat import SOURCE_TREE as _fmu  # in an FMU: SLAVE_BOOTSTRAP

from crane_fmi.slave_base import TableSlave   # first: it imports pythonfmu without its builder
from pythonfmu.enums import Fmi2Status
from pythonfmu.fmi2slave import Fmi2Slave

from crane_fmi.fast_path import FastPath, shim_attach_function
from truck_crane.signals import INPUT_INDEX

# The parameter table (truck_crane/data/ad16.toml) is read at import. A damaged one
# must not stop the class from loading (pythonfmu answers that with fmi2Fatal and a
# traceback): the class then has the inputs and outputs only, and initialization
# refuses with fmi2Error and one line naming the file and, for TOML, the line.
# (Plain statements and a default argument: pythonfmu runs this file again at every
# instantiation with new locals, see crane_fmi.pythonfmu_compat.)
try:
    from crane_fmi.tables.truck_crane import DEFAULT_EXPERIMENT, INPUT_BLOCK, INPUT_VRS, OUTPUT_BLOCK, TABLE
    from truck_crane.parameters import ParameterError, resolve_parameters
    from truck_crane.simulator import CraneSimulator
    _TABLE_PROBLEM = ""
except (OSError, ValueError, KeyError, TypeError) as _exc:     # truck_crane.parameters.ParameterTableError is one
    import truck_crane as _package
    from crane_fmi.variables import VariableTable, boolean_output, real_input, real_output
    from truck_crane.signals import INPUTS as _INPUTS, OUTPUTS as _OUTPUTS
    import numpy as _np
    _TABLE_FILE = _os.path.join(_os.path.dirname(_os.path.abspath(_package.__file__)), "data", "ad16.toml")
    _TABLE_PROBLEM = ((str(_exc) if type(_exc).__name__ == "ParameterTableError" else
                       f"the parameter table {_TABLE_FILE} cannot be read: {type(_exc).__name__}: {_exc}")
                      + "; extract the FMU again, or rebuild it (truck-crane build)")
    _variables = []
    for _s in _INPUTS:
        _variables.append(real_input(_s.name, _s.unit, _s.description or _s.name, 0.0))
    for _s in _OUTPUTS:
        _variables.append(boolean_output(_s.name, _s.description or _s.name) if _s.type == "Boolean"
                          else real_output(_s.name, _s.unit, _s.description or _s.name))
    TABLE = VariableTable(_variables)          # the same value references as the full table's
    INPUT_VRS = _np.arange(len(_INPUTS), dtype=_np.intp)
    INPUT_BLOCK, OUTPUT_BLOCK = slice(0, len(_INPUTS)), slice(len(_INPUTS), len(_INPUTS) + len(_OUTPUTS))
    DEFAULT_EXPERIMENT = (0.0, 20.0, 0.01)    # crane_fmi.tables.truck_crane's
    CraneSimulator = None

    class ParameterError(ValueError):
        """The table's problem, refused as a parameter check's would be."""

    def resolve_parameters(values, problem=_TABLE_PROBLEM):
        raise ParameterError(problem)

_FOREIGN = _fmu.check(("crane_fmi.slave_base", "truck_crane.simulator") if not _TABLE_PROBLEM
                      else ("crane_fmi.slave_base",))


#: outputs q[11], q[12], q[13], q[15] and the start parameters of those drive coordinates
_START_OUTPUTS = [TABLE.value_reference(f"q[{i}]") for i in (11, 12, 13, 15)]
_START_PARAMETERS = _START_OUTPUTS if _TABLE_PROBLEM else [   # no parameters: the outputs stay
    TABLE.value_reference(n) for n in ("slew.angle_start", "luff.angle_start", "hoist.rope_length_start",
                                       "boom.length_start")]


class TruckCrane(TableSlave, Fmi2Slave, metaclass=_fmu.metaclass):
    """18-coordinate truck-crane dynamics (Mijailovic), AD-16 parameters, drives, rope, supports."""

    variable_table = TABLE
    bundle_problem = _FOREIGN
    bundle_guard = _fmu.guard
    default_experiment_values = DEFAULT_EXPERIMENT

    # __init__ stays the mixin's (cheap: pythonfmu instantiates the class at build
    # time, and fmi2Reset re-creates the object, which is how reset works).
    simulator = None
    _fast_path = None       # crane_fmi.fast_path.FastPath, False where there is none

    # ------------------------------------------------------------ life cycle
    def enter_initialization_mode(self):
        super().enter_initialization_mode()
        if not (self.failed or self._initialized or self._terminated):
            # in initialization mode the drive coordinates' outputs are their start
            # parameters (a master iterating there passes them on, e.g. the luff angle
            # to a controller); the other outputs need the statics of exitInitialization.
            # An instance attribute: after initialization get_real is the class's again
            self.get_real = self._get_real_initializing

    def _get_real_initializing(self, vrs):
        try:
            v = self.values
            v[_START_OUTPUTS] = v[_START_PARAMETERS]
        except BaseException as exc:  # never let anything reach the C wrapper
            self.report_error(f"start outputs failed: {self._why(exc)}")
        return TableSlave.get_real(self, vrs)

    def exit_initialization_mode(self):
        self.__dict__.pop("get_real", None)
        # The physics package validates first, so the host log carries its message
        # (parameter name, value and allowed range, including the ranges that
        # depend on other parameters); the mixin's own range check then passes.
        try:
            if not (self.failed or self._initialized or self._terminated):
                resolve_parameters(self.parameter_values())
        except ParameterError as exc:
            self.report_error(str(exc))
            return
        except BaseException as exc:  # never let anything reach the C wrapper
            self.report_error(f"parameter check failed: {type(exc).__name__}: {exc}")
            return
        super().exit_initialization_mode()
        self._offer_fast_path()

    def terminate(self):
        super().terminate()
        if self._fast_path:     # status OK: a host sees it with debug logging on
            self._log_safely(f"{self._fast_path.steps} steps ran in the shim's fast path", Fmi2Status.ok)

    def do_step(self, current_time, step_size):
        ok = super().do_step(current_time, step_size)
        if ok:
            self._offer_fast_path()
        return ok

    def _offer_fast_path(self):
        """After a step (or the initialization) Python completed: the C shim may run the
        next steps itself (crane_fmi.fast_path); without it every step runs here."""
        try:
            if self.failed or not self._initialized or self._terminated or self._fast_path is False:
                return
            if self._fast_path is None:
                attach = shim_attach_function(self.resources, type(self).__name__)
                self._fast_path = FastPath(self, attach, INPUT_BLOCK, OUTPUT_BLOCK) if attach else False
            if self._fast_path:
                self._fast_path.offer()
        except BaseException as exc:  # never let anything reach the C wrapper
            self._fast_path = False
            self._log_safely(f"the shim's fast path is off: {self._why(exc)}", Fmi2Status.warning)

    def initialize_model(self, parameters):
        self.simulator = self._new_simulator(parameters)
        self.simulator.initialize(self.time)
        hoist_force = INPUT_VRS[INPUT_INDEX["hoist.force"]]
        if self.values[hoist_force] == 0.0:
            # force hoist mode: start from the static rope force unless the host set one
            self.values[hoist_force] = self.simulator.inputs[INPUT_INDEX["hoist.force"]]
        self.simulator.set_inputs(self.values[INPUT_BLOCK])
        self.values[OUTPUT_BLOCK] = self.simulator.outputs(copy=False)
        eom = getattr(self.simulator.model, "eom", None)
        kernel = getattr(eom, "name", "unknown")
        if getattr(eom, "native_unusable", None):       # a broken library: the one line that says so
            self.log(f"{self.instance_name}: {eom.native_unusable}", Fmi2Status.warning)
        self.log(f"{self.instance_name}: initialized at t={self.time:g} s, {kernel} kernel, "
                 f"truck_crane from {_os.path.dirname(CraneSimulator.__init__.__code__.co_filename)}", Fmi2Status.ok)

    @staticmethod
    def _new_simulator(parameters):
        return CraneSimulator(parameters)

    def advance(self, time, step_size):
        # inputs and outputs are contiguous blocks of self.values: two slice copies
        sim = self.simulator
        sim.set_inputs(self.values[INPUT_BLOCK])
        sim.step(step_size)
        self.values[OUTPUT_BLOCK] = sim.outputs(copy=False)
        if sim.stop_event:        # held at an end stop (force-mode drive, two-blocking)
            self.log(f"{self.instance_name}: t={time + step_size:g} s: {sim.stop_event}", Fmi2Status.warning)

    def step_results_finite(self):
        return self.simulator.outputs_finite()     # the native step's flag: no scan

    # ------------------------------------------------------------ FMU state
    def get_model_state(self):
        return self.simulator.state_vector()

    def set_model_state(self, state):
        self.simulator.set_state_vector(state)
