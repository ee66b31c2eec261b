"""NullCrane: the TruckCrane FMU's interface and FMI adapter without the physics.

Same variable table (14 inputs, 73 outputs, 116 parameters) and the same TableSlave
get/set/do_step path as TruckCrane, but ``advance`` does nothing. Under
fmpy.simulate_fmu it measures what the host and the adapter cost per step alone
(bench/bench_fmu.py builds it next to TruckCrane.fmu).
"""
from crane_fmi.slave_base import TableSlave   # first: it imports pythonfmu without its builder
from pythonfmu.fmi2slave import Fmi2Slave

from crane_fmi.tables.truck_crane import DEFAULT_EXPERIMENT, TABLE


class NullCrane(TableSlave, Fmi2Slave):
    """TruckCrane's interface with no physics (benchmark floor)."""

    variable_table = TABLE
    default_experiment_values = DEFAULT_EXPERIMENT

    def advance(self, time, step_size):
        pass
