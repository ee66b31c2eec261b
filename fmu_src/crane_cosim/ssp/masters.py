"""Fixed-step co-simulation masters on fmpy: Jacobi and Gauss-Seidel.

Both masters share the data flow of Ecos's ``fixed_step_algorithm``, so
that the Jacobi master reproduces Ecos step for step:

* outputs are read right after the FMUs step (the *connection values*);
* every connection then copies its start value, transformed, to its end;
* inputs are set and all recorded variables are read again, so a recorded
  row at :math:`t_{k+1}` holds the inputs used for the next step.

**Jacobi**: all components step from :math:`t_k` with the inputs computed
at :math:`t_k`, then values are exchanged.

**Gauss-Seidel**: components step one after the other *in the order of the
ssd's ``ssd:Elements``*; before a component steps, the connections ending
at it are refreshed from the latest outputs, so a component sees the
outputs at :math:`t_{k+1}` of every component listed before it.

Initialization: instantiate → setupExperiment → set parameters →
enterInitializationMode → as many passes of (read outputs, exchange, set
inputs) as there are components (stopping early once nothing changes) →
exitInitializationMode → one more exchange.

Each FMU is a :class:`~crane_cosim.fmu_session.FmuSession`: a call it refuses
raises :class:`~crane_cosim.fmu_session.FmuRefused` with the FMU's own message.
The run loop is :func:`crane_cosim.drive.drive`.
"""

from ..fmu_session import FmuSession
from .errors import SSPError

MASTERS = ("jacobi", "gauss-seidel")


class FixedStepMaster:
    """Couples the FMUs of a :class:`~crane_cosim.ssp.validation.SystemPlan`.

    Parameters
    ----------
    plan : SystemPlan
    recorded : sequence of str
        ``'Component.variable'`` names read after every step.
    algorithm : {'jacobi', 'gauss-seidel'}
    """

    def __init__(self, plan, recorded, algorithm="jacobi"):
        if algorithm not in MASTERS:
            raise ValueError(f"unknown master {algorithm!r}; choose one of {', '.join(MASTERS)}")
        self.plan = plan
        self.algorithm = algorithm
        self.instances = {}
        self.connection_values = {}
        self.recorded = list(recorded)
        self._incoming = {name: [c for c in plan.connections if c.end_component == name]
                          for name in plan.components}
        self._reads = {name: sorted({c.start_variable.name for c in plan.connections if c.start_component == name})
                       for name in plan.components}
        self._recorded_by_component = {}
        for full_name in self.recorded:
            component, variable = full_name.split(".", 1)
            self._recorded_by_component.setdefault(component, []).append(variable)
        try:
            for name, component in plan.components.items():
                self.instances[name] = FmuSession(component.fmu_path, name, component.model_description)
        except BaseException:
            self.close()
            raise

    def _read_outputs(self, names):
        for name in names:
            values = self.instances[name].get(self._reads[name])
            self.connection_values.update({f"{name}.{variable}": value for variable, value in values.items()})

    def _exchange(self, names):
        """Set the inputs of the named components from the connection values."""
        changed = False
        for name in names:
            inputs = {}
            for connection in self._incoming[name]:
                value = self.connection_values[connection.start_name]
                if connection.transformation is not None:
                    value = connection.transformation.apply(value)
                inputs[connection.end_variable.name] = value
                if self.connection_values.get(connection.end_name) != value:
                    changed = True
                self.connection_values[connection.end_name] = value
            self.instances[name].set(inputs)
        return changed

    def read_recorded(self):
        """Values of the recorded variables, as a ``{'Component.variable': value}`` dict."""
        values = {}
        for component, variables in self._recorded_by_component.items():
            read = self.instances[component].get(variables)
            values.update({f"{component}.{variable}": value for variable, value in read.items()})
        return values

    def _instantiate(self, name, start_time, stop_time):
        """Instantiate, set up the experiment and apply the bound parameters."""
        session = self.instances[name]
        session.instantiate()
        session.setup_experiment(start_time, stop_time)
        try:
            session.set({parameter.variable: parameter.value for parameter in self.plan.components[name].parameters})
        except Exception as error:
            raise SSPError(f"component {name!r}: setting parameters failed ({error})") from None

    def initialize(self, start_time, stop_time):
        """Run the initialization sequence and exchange initial outputs."""
        names = list(self.instances)
        for name in names:
            self._instantiate(name, start_time, stop_time)
        for instance in self.instances.values():
            instance.enter_initialization_mode()
        for _ in range(max(1, len(names))):
            self._read_outputs(names)
            if not self._exchange(names):
                break
        for instance in self.instances.values():
            instance.exit_initialization_mode()
        self._read_outputs(names)
        self._exchange(names)

    def step(self, time, step_size):
        """One macro step from ``time`` (the recorded values: :meth:`read_recorded`)."""
        names = list(self.instances)
        if self.algorithm == "jacobi":
            for name in names:
                self.instances[name].step(time, step_size)
            self._read_outputs(names)
        else:
            for name in names:
                self._exchange([name])
                self.instances[name].step(time, step_size)
                self._read_outputs([name])
        self._exchange(names)

    def close(self):
        """Terminate and free every FMU."""
        for instance in self.instances.values():
            instance.close()
        self.instances = {}
