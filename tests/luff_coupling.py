"""The crane (truck_crane.CraneSimulator, force-mode luff) coupled with the luffing circuit
(crane_parts.luff_hydraulics) in this process, stepped as the SSP runner's masters step
the FMUs (crane_cosim/ssp/masters.py): Jacobi (both from the outputs at t_k) or
Gauss-Seidel (crane first, the hydraulics from the crane's outputs at t_k+1).

The connections are those of ssp/luff_hydraulics: crane luff.cylinder_length and
luff.cylinder_velocity -> hydraulics position and velocity, hydraulics coupling force ->
crane luff.cylinder_force; the valve command and the line break are given as functions
of time (no controller)."""
from __future__ import annotations

import numpy as np

from crane_parts.luff_hydraulics import LuffHydraulics, LuffHydraulicsParameters
from crane_cosim.ssp_packages import hydraulics_from_crane
from truck_crane.signals import INPUT_INDEX, OUTPUT_INDEX
from truck_crane.simulator import CraneSimulator

#: the crane of ssp/luff_hydraulics/crane.ssv: 3 t at 50 deg, force-mode luff, and the
#: cylinder damper that coupling.force compensates (coupling.impedance, its default)
CRANE = {"luff.mode": 1, "load.mass": 3000.0, "luff.angle_start": 0.8726646259971648,
         "luff.cylinder_damping": LuffHydraulicsParameters().coupling_impedance}
FIELDS = {"cylinder.initial_force": "initial_force", "cylinder.retracted_length": "retracted_length",
          "cylinder.stroke": "stroke"}


def couple(duration, step, master="jacobi", command=lambda t: 0.0, line_break=lambda t: 0.0, crane=None,
           hydraulics=None):
    """Run the coupled pair: a dict of arrays over the communication points (NaN after a
    failure) with ``"failed"`` the reason it stopped early ("" if it did not), and the model.

    Parameters
    ----------
    duration, step : float
        [s]
    master : {"jacobi", "gauss-seidel"}
    command, line_break : callable
        Valve command and fault.line_break as functions of time (held over each step).
    crane, hydraulics : dict, optional
        Crane parameter overrides on top of :data:`CRANE`; LuffHydraulicsParameters
        field overrides on top of the set the SSP package computes from the crane.
    """
    crane = {**CRANE, **(crane or {})}
    computed = hydraulics_from_crane(crane)
    params = LuffHydraulicsParameters(**{FIELDS[k]: v for k, v in computed.items()}, **(hydraulics or {}))
    model = LuffHydraulics(params)
    state = model.initial_state(0.0)
    sim = CraneSimulator(crane)
    u = sim.inputs.copy()
    i_force = INPUT_INDEX["luff.cylinder_force"]
    o_len, o_vel, o_q12 = (OUTPUT_INDEX[n] for n in ("luff.cylinder_length", "luff.cylinder_velocity", "q[12]"))
    force = model.outputs(state, 0.0)[1]
    u[i_force] = force
    sim.set_inputs(u)
    sim.initialize()
    n = int(round(duration / step))
    names = ("time", "q12", "length", "velocity", "force", "coupling_force", "p_a", "p_b", "p_line", "p_pump",
             "pump_flow", "pump_power", "cbv_opening", "piston")
    rows = np.full((n + 1, len(names)), np.nan)

    def record(k, y, v):
        out = model.outputs(state, v)
        rows[k] = (k * step, y[o_q12], y[o_len], y[o_vel], out[0], out[1], out[2], out[3], out[4], out[5], out[6],
                   out[7], out[10], state[5])

    y = sim.outputs()
    record(0, y, 0.0)
    failed = ""
    for k in range(n):
        t = k * step
        try:
            if master == "jacobi":
                x, v = y[o_len], y[o_vel]
                sim.step(step)
            else:
                sim.step(step)
                x, v = sim.outputs()[o_len], sim.outputs()[o_vel]
            state = model.step(state, x, v, command(t), step, line_break(t))
        except (RuntimeError, ValueError) as exc:      # the crane's SimulationError is a RuntimeError
            failed = f"t={t:g} s: {exc}"
            break
        y = sim.outputs()
        u[i_force] = model.outputs(state, v)[1]
        sim.set_inputs(u)
        record(k + 1, y, v)
        if sim.tipped:
            failed = f"t={t + step:g} s: tipped over"
            break
    out = {name: rows[:, i] for i, name in enumerate(names)}
    out["failed"] = failed
    return out, model


def pressures(run):
    """All node pressures of a run, gauge [Pa]."""
    return np.concatenate([run[n][np.isfinite(run[n])] for n in ("p_a", "p_b", "p_line", "p_pump")])

