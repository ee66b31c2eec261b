"""Time integration with bounded sub-steps and the output vector (section 8).

``CraneSimulator`` is the object the FMU slave, the Python API and the tests drive:
set inputs, ``step(h)``, read ``outputs()``. Each call to ``step`` integrates with
classical RK4 on equal sub-steps no longer than ``solver.max_step``; inputs are held
over the interval. The state is a small tuple that can be saved and restored exactly.
"""
from __future__ import annotations

import math
from functools import partial

import numpy as np

from .model import FORCE, G_LOAD, G_TIP, I_ED, I_EI, I_LU, I_VW, KINEMATIC, N_Q, N_X, ROPE_MIN, CraneModel
from .signals import INPUT_INDEX, INPUTS, OUT, OUTPUTS
from .substep import choose_sub_step, warn_if_tiny
from .native import ADVANCE_BAD_INPUT, ADVANCE_NON_FINITE, ADVANCE_OUTPUTS_NAN, ADVANCE_TIPPED
from .modal_damping import modal_damping_matrix
from .statics import initial_state, unloaded_static_state

SIDES = ((0, 1), (2, 3), (0, 2), (1, 3))     # front, rear, left, right support pairs
# The modal damping matrix is built from the modes of one configuration; the simulator
# rebuilds it where slew (q11), luff (q12), hook distance (q13) or boom length (q15) has
# moved from there by more than these (rad, rad, m, m). Within them every mode below
# 100 Hz keeps 1.5-6.5 % and the bearing mode 2.1-2.9 % (measured with all four moved at
# once); with the start matrix after a 90 deg slew a support mode had 12 %, after 180 deg
# the bearing mode 1.6 % and the slewing-plane boom mode 0.7 %.
DAMPING_CONFIG = np.array([11, 12, 13, 15])
DAMPING_REBUILD = np.array([math.radians(30.0), math.radians(5.0), 3.0, 1.0])


class SimulationError(RuntimeError):
    """A step could not be completed; the simulator keeps its last good state."""


def pad_area(v) -> float:
    """Bearing area of one support [m2] in the support mode of the resolved parameters ``v``."""
    return v["support.pad_area_tyre"] if v["support.mode"] == 1 else v["support.pad_area_outrigger"]


class CraneSimulator:
    """Stateful crane simulation for co-simulation style stepping.

    Parameters
    ----------
    parameters : dict, optional
        Overrides of the AD-16 parameter set by name.
    backend : {"auto", "native", "python"}
    """

    def __init__(self, parameters: dict | None = None, backend: str = "auto"):
        self.model = CraneModel(parameters, backend)
        # one native call per communication step where the compiled library has it
        from .native import NativeStepper
        self._stepper = NativeStepper.for_model(self.model)
        self.inputs = np.zeros(len(INPUTS))
        self.t = 0.0
        self.x = None
        self._damping_ref = None    # state whose configuration C_modal was built from
        self.tipped = False
        self._out = None            # outputs at (t, x, inputs), computed on demand
        self._out_finite = True     # native path: crane_outputs' finiteness flag for _out
        self._reuse = None          # Python path: (x bytes, u bytes, x') of the last outputs
        # coordinates held at their end stops here (the kinematic drives' followers stop
        # those): force-mode luff and telescope, and the hook at the head (q13 >= ROPE_MIN,
        # two-blocking) for every rope that is not rigid
        m, par = self.model, self.model.par
        self._stops = [(i, *m.limits[i]) for i, mode in ((12, par["luff.mode"]), (15, par["telescope.mode"]))
                       if mode == FORCE]
        if m.hoist_mode != KINEMATIC:
            self._stops.append((13, ROPE_MIN, math.inf))
        self.at_stop = False        # a stop of this list holds its coordinate
        self.stop_event = ""        # the stop that engaged in the last step ("" if none)

    # ---- life cycle --------------------------------------------------------------
    def initialize(self, t0: float = 0.0) -> None:
        """Static equilibrium start (eq. 13); in force hoist mode the hoist.force input
        is set to the static rope force unless the caller sets it afterwards."""
        # statics and linearization on the native evaluation where there is one (same
        # equations, about 20 times faster: most of the FMU's initialization time)
        fast = self._stepper
        self.x, u0 = initial_state(self.model, fast.evaluate if fast else None)
        if self.model.hoist_mode == KINEMATIC:   # the rigid rope starts taut: l_w = q13
            self.x[I_LU], self.x[I_VW] = self.x[13], -self.x[N_Q + 13]
        # the paper's zero of q8: the static state of the same crane without the load
        # (lift case 4 starts there)
        unloaded = self.x if int(self.model.par["load.lift_case"]) == 4 else unloaded_static_state(self.model)[0]
        self.model.q8_unloaded = float(unloaded[8])
        if fast is not None:
            fast.set_q8_unloaded(self.model.q8_unloaded)
        # structural damping per mode, from the modes of this static state
        self._build_damping(self.x)
        # the RK4 sub-step from every contact state the run can enter (truck_crane.substep)
        self.sub_step, self.sub_step_cause = choose_sub_step(self.model, self.x, fast)
        warn_if_tiny(self.sub_step, self.sub_step_cause, self.model.par)
        if self.model.hoist_mode == 1:
            self.inputs[INPUT_INDEX["hoist.force"]] = u0[6]
        self.t = float(t0)
        self.t0 = float(t0)
        self.tipped = False
        self._out = None

    def set_input(self, name: str, value: float) -> None:
        self.inputs[INPUT_INDEX[name]] = value
        self._out = None

    def set_inputs(self, values) -> None:
        self.inputs[:] = values
        self._out = None

    def step(self, h: float) -> None:
        """Advance by the communication interval h (> 0)."""
        if not (h > 0.0 and math.isfinite(h)):
            raise SimulationError(f"step size {h!r} is not a positive finite number")
        x = self.x
        for i, lo, hi in self._damping_box:          # plain floats: on the per-step hot path
            if not lo <= x[i] <= hi:
                self._build_damping(x)
                break
        # anti-two-block: with the hook block at the boom head, telescoping out is cut off
        # (it would stretch the rope until the crane tips); the cut command stays the
        # simulator's input, so the outputs are those of what was integrated
        if (self.at_stop and self.model.hoist_mode != KINEMATIC and abs(self.x[13] - ROPE_MIN) < 1e-9
                and self.inputs[_TELE_CMD] > 0.0):
            self.inputs[_TELE_CMD] = 0.0
            self._out = None
        self._step(h)

    def _step(self, h: float) -> None:
        if self._stepper is not None:
            self._step_native(h)
            return
        bad = ~np.isfinite(self.inputs)
        if bad.any():
            raise self._bad_input(int(np.flatnonzero(bad)[0]))
        n = max(1, math.ceil(h / self.sub_step - 1e-9))
        dt = h / n
        x, u, f = self.x, self.inputs.copy(), self.model.evaluate
        rigid = self.model.hoist_mode == KINEMATIC
        reuse = self._reuse if not rigid else None   # x' the outputs evaluated at this (x, u)
        for s in range(n):
            if rigid:
                # the rope taut or slack for the whole sub-step, as at its start
                k1, slack = self.model.rope_stage(x, u)
                f = partial(self.model.evaluate, slack=slack)
            elif s == 0 and reuse is not None and reuse[0] == x.tobytes() and reuse[1] == u.tobytes():
                k1 = reuse[2]
            else:
                k1 = f(x, u)
            k2 = f(x + 0.5 * dt * k1, u)
            k3 = f(x + 0.5 * dt * k2, u)
            k4 = f(x + dt * k3, u)
            x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if rigid:
                self._rigid_rope_after(x, u, slack)
        if not np.all(np.isfinite(x)):
            raise self._non_finite(h)
        lift = -x[:4].min()
        if lift > self.model.par["stability.max_lift"]:
            self.tipped = True
            raise self._tipped_over(h, int(np.argmin(x[:4])), lift)
        self.x = x
        self.t += h
        self._out = None
        self._hold_end_stops()
        o = self.outputs(copy=False)
        if not self.tipped:
            lift = -self.x[:4]
            tip = self.model.par["stability.tip_lift"]
            self.tipped = any(lift[a] > tip and lift[b] > tip for a, b in SIDES)
            o[_TIPPED] = float(self.tipped)

    def _rigid_rope_after(self, x: np.ndarray, u: np.ndarray, slack: bool) -> None:
        """Rigid rope after a sub-step (crane_step.c: rigid_rope_after), x in place.

        Taut: the winch's paid-out length and speed are q13's.  Slack, once the tip-load
        distance reaches the rope length: the rope re-tightens in a plastic impact, an
        impulse along q13 (the coordinates of the other kinematic drives held) that
        leaves the load moving with the winch.  Dissipated: the kinetic energy of the
        velocity change, 0.5 rel^2 / (M_ff^-1)_13,13 (Carnot); the rest of the change of
        T is work of the winch (a moving constraint) and the drives held, booked as
        input.  The overshoot within the sub-step is given to the rope length."""
        if not slack:
            x[I_LU], x[I_VW] = x[13], -x[N_Q + 13]
            return
        if x[I_LU] - x[13] > 0.0:
            return
        x[I_LU] = x[13]
        target = -x[I_VW]
        rel = x[N_Q + 13] - target            # > 0: the load moves away from the tip
        if not rel > 0.0:
            return
        m = self.model
        M = m.evaluate(x, u, diagnostics=True, slack=True)[1]["M"]
        free = m.drives_slack.free
        j = int(np.flatnonzero(free == 13)[0])
        e = np.zeros(len(free))
        e[j] = 1.0
        y = np.linalg.solve(M[np.ix_(free, free)], e)
        qd = x[N_Q:2 * N_Q]                   # a view: the impulse changes x
        t0 = 0.5 * float(qd @ M @ qd)
        qd[free] -= (rel / y[j]) * y
        qd[13] = target
        loss = 0.5 * rel * rel / y[j]
        x[I_ED] += loss
        x[I_EI] += 0.5 * float(qd @ M @ qd) - t0 + loss

    def _step_native(self, h: float) -> None:
        """step() as one C call (crane_advance): same checks, state and outputs."""
        st = self._bind_native()
        r = st.advance(h, self.sub_step, self.tipped)
        if r < 0:
            info = st.info
            if r == ADVANCE_BAD_INPUT:
                raise self._bad_input(info.index)
            if r == ADVANCE_NON_FINITE:
                raise self._non_finite(h)
            self.tipped = True
            raise self._tipped_over(h, info.index, info.lift)
        self.t += h
        self.tipped = bool(r & ADVANCE_TIPPED)
        self._out = st.out
        self._out_finite = not r & ADVANCE_OUTPUTS_NAN
        if self._stops and self._hold_end_stops():
            self._out = None                      # the state moved: outputs again
        elif self.at_stop:
            self._out[_AT_STOP] = 1.0

    def _bind_native(self):
        """The stepper, with self.x and self.inputs being its buffers (the C code works
        on those in place; arrays assigned by initialize, set_state or a caller are
        copied in)."""
        st = self._stepper
        if self.x is not st.x:
            st.x[:] = self.x
            self.x = st.x
        if self.inputs is not st.u:
            st.u[:] = self.inputs
            self.inputs = st.u
        return st

    # ---- steps run by C code on the native buffers (the FMU's shim) -----------------
    def native_step_binding(self) -> dict | None:
        """What C code needs to run the next steps as :meth:`step` would, on the native
        stepper's buffers, or None if the next step needs Python (no native stepper, a
        stop held, outputs not current). C may run a step alone only if it does not
        leave ``damping_box``, does not reach a stop of ``stops`` and the native step
        succeeds with finite outputs; afterwards :meth:`resume_after_native_steps`."""
        st = self._stepper
        if st is None or self.at_stop or self._out is not st.out or not self._out_finite:
            return None
        self._bind_native()
        return dict(st.c_binding(), nx=N_X, sub_step=self.sub_step, tipped=self.tipped, t=self.t,
                    damping_box=self._damping_box, stops=tuple(self._stops))

    def resume_after_native_steps(self, t: float, tipped: bool) -> None:
        """Take over after C code ran steps on the binding's buffers (state, inputs and
        outputs are there already): the time and the tipping latch it moved."""
        self.t = float(t)
        self.tipped = bool(tipped)
        self._out = self._stepper.out
        self._out_finite = True
        self.stop_event = ""

    def _build_damping(self, x) -> None:
        """Structural damping per mode (truck_crane.modal_damping) from the modes at the
        configuration of x (its rates taken as zero), in place: the native stepper reads
        the same array. A function of x alone, so a restored state rebuilds it exactly."""
        x0 = np.array(x, dtype=float)
        x0[N_Q:2 * N_Q] = 0.0
        fast = self._stepper
        self.model.C_modal[...] = 0.0
        self.model.C_modal[...] = modal_damping_matrix(self.model, x0, fast.evaluate if fast else None)[0]
        self._damping_ref = x0
        self._damping_box = tuple((int(i), float(x0[i] - d), float(x0[i] + d))
                                  for i, d in zip(DAMPING_CONFIG, DAMPING_REBUILD))
        self._out = None
        self._reuse = None                   # x' cached with the old matrix, both paths
        if fast is not None:
            fast.info.reuse_valid = 0

    # ---- failed steps (both paths) -----------------------------------------------
    def _bad_input(self, i: int) -> SimulationError:
        return SimulationError(f"input {INPUTS[i].name} = {self.inputs[i]!r} is not finite")

    def _non_finite(self, h: float) -> SimulationError:
        return SimulationError(f"the solution became non-finite in [{self.t}, {self.t + h}]")

    def _tipped_over(self, h: float, i: int, lift: float) -> SimulationError:
        return SimulationError(
            f"the crane tipped over at t = {self.t + h:.3f} s: support S{i} lifted {lift:.3f} m "
            f"(beyond stability.max_lift = {self.model.par['stability.max_lift']} m, where the "
            "model's small-tilt chassis kinematics end); state kept at t = {:.3f} s".format(self.t))

    # ---- outputs -------------------------------------------------------------------
    def outputs(self, copy: bool = True) -> np.ndarray:
        """Output vector in :data:`truck_crane.signals.OUTPUTS` order (Booleans 0/1).

        A new array; with ``copy=False`` the simulator's own, which the next step or
        set_* call overwrites (for callers that copy it at once, e.g. the FMU)."""
        if self._out is None:
            self._out = self._compute_outputs()
            if self.at_stop:
                self._out[_AT_STOP] = 1.0
        return self._out.copy() if copy else self._out

    def _hold_end_stops(self) -> bool:
        """Put a coordinate that went past its stop back on it with no speed into it (an
        inelastic stop; the energy it takes is booked as dissipated).  True if one moved."""
        x, self.stop_event = self.x, ""
        past = [(i, lo, True) if x[i] < lo else (i, hi, False)
                for i, lo, hi in self._stops if not lo <= x[i] <= hi]
        if past:
            e0 = self._mechanical_energy()
            for i, bound, lower in past:
                x[i] = bound
                if (x[N_Q + i] < 0.0) == lower:          # no speed further into the stop
                    x[N_Q + i] = 0.0
            x[I_ED] += e0 - self._mechanical_energy()
            self._out = None
            self._reuse = None
            if not self.at_stop:
                self.stop_event = ", ".join(f"{_STOP_NAMES[i]} at its {'lower' if lower else 'upper'} "
                                            f"end stop ({bound:g})" for i, bound, lower in past)
        self.at_stop = any(abs(x[i] - lo) < 1e-9 or abs(x[i] - hi) < 1e-9 for i, lo, hi in self._stops)
        return bool(past)

    def _mechanical_energy(self) -> float:
        """T + V at the current state (the outputs' evaluation, diagnostics)."""
        evaluate = self._stepper.evaluate if self._stepper is not None else self.model.evaluate
        _, d = evaluate(self.x, self.inputs, diagnostics=True)
        return float(d["T"] + d["V"])

    def outputs_finite(self) -> bool:
        """True if every output is finite (the native step reports it as a flag)."""
        o = self.outputs(copy=False)
        return self._out_finite if self._stepper is not None else bool(np.isfinite(o).all())

    def _compute_outputs(self) -> np.ndarray:
        if self._stepper is not None:
            st = self._bind_native()
            self._out_finite = st.fill_outputs(self.tipped)
            return st.out
        return self._python_outputs(self.model.evaluate)

    def _python_outputs(self, evaluate) -> np.ndarray:
        """The outputs from ``evaluate(x, u, diagnostics=True)`` (``CraneModel.evaluate``
        or ``NativeStepper.evaluate``); crane_outputs.c mirrors this."""
        m, x = self.model, self.x
        xdot, d = evaluate(x, self.inputs, diagnostics=True)
        if evaluate == self.model.evaluate:  # first RK4 stage of the next step (same bits)
            self._reuse = (x.tobytes(), self.inputs.tobytes(), xdot)
        q, qd = x[:N_Q], x[N_Q:2 * N_Q]
        v = m.par
        o = np.empty(len(OUTPUTS))
        o[OUT.q], o[OUT.qd] = q, qd
        s = d["support"]
        o[OUT.S_force] = s
        o[OUT.S_lifted] = q[:4] <= 0.0
        o[OUT.stability_min_support_force] = s.min()
        o[OUT.stability_margin] = s.min() / (m.carried_weight(d["on_ground"], d["rope"]) / 4)
        o[OUT.stability_tipped] = float(self.tipped)
        o[OUT.rope_force] = d["rope"]
        o[OUT.rope_slack] = d["rope"] <= 0.0
        o[OUT.load_x], o[OUT.load_y], o[OUT.load_z] = d["r"][G_LOAD]
        o[OUT.load_on_ground] = d["on_ground"]
        o[OUT.boom_tip_x], o[OUT.boom_tip_y], o[OUT.boom_tip_z] = d["r"][G_TIP]
        o[OUT.boom_deflection_vertical] = q[8] * q[15]
        o[OUT.boom_deflection_horizontal] = q[7] * q[15]
        o[OUT.bearing_tilt] = q[14]
        o[OUT.bearing_moment] = v["bearing.stiffness"] * (q[14] + v["bearing.damping_beta"] * qd[14])
        o[OUT.luff_cylinder_length], o[OUT.luff_cylinder_velocity] = d["lc"], d["dlc"] * qd[12]
        o[OUT.luff_cylinder_force_required] = d["drive"][12] / d["dlc"]
        o[OUT.slew_drive_torque], o[OUT.luff_drive_torque] = d["drive"][11], d["drive"][12]
        o[OUT.hoist_drive_force] = d["rope"] / m.falls
        o[OUT.telescope_drive_force] = d["drive"][15]
        o[OUT.hoist_rope_unstretched] = x[I_LU]
        o[OUT.drive_at_end_stop] = d["at_stop"]
        o[OUT.energy_kinetic], o[OUT.energy_potential] = d["T"], d["V"]
        o[OUT.energy_dissipated], o[OUT.energy_input] = x[I_ED], x[I_EI]
        o[OUT.boom_dip_vertical_paper] = q[8] - m.q8_unloaded
        o[OUT.S_pressure] = s / pad_area(v)
        o[OUT.ground_pressure_exceeded] = o[OUT.S_pressure].max() > v["ground.allowable_pressure"]
        return o

    # ---- state ---------------------------------------------------------------------
    def get_state(self):
        """Everything that determines the future: time, state vector, latches, inputs."""
        return (self.t, self.x.copy(), self.tipped, self.inputs.copy(), self.sub_step,
                self._damping_ref.copy())

    def set_state(self, state) -> None:
        t, x, tipped, u, self.sub_step, ref = state
        self.t, self.x, self.tipped = float(t), np.array(x, dtype=float), bool(tipped)
        self.inputs = np.array(u, dtype=float)
        self._out = None
        if self._damping_ref is None or not np.array_equal(ref, self._damping_ref):
            self._build_damping(ref)

    def state_vector(self) -> np.ndarray:
        """The state as float64 numbers: t, tipped, sub-step, x, inputs, and the state
        whose configuration the modal damping was built from."""
        return np.concatenate(([self.t, float(self.tipped), self.sub_step], self.x, self.inputs,
                               self._damping_ref))

    def set_state_vector(self, v) -> None:
        """Restore :meth:`state_vector`; ``ValueError`` naming what does not fit."""
        v = np.asarray(v, dtype=float)
        n_u = len(self.inputs)
        n = 3 + 2 * N_X + n_u
        if v.shape != (n,):
            raise ValueError(f"crane state has {v.size} numbers, expected {n}")
        if not np.isfinite(v).all():
            raise ValueError("crane state holds non-finite numbers")
        if v[1] not in (0.0, 1.0):
            raise ValueError(f"crane state: tipped flag {float(v[1])!r} is neither 0 nor 1")
        # the sub-step follows from the parameters: a state of the same crane has the same
        own = getattr(self, "sub_step", None)
        if own is not None and abs(v[2] - own) > 1e-12 * own:
            raise ValueError(f"crane state: sub-step {float(v[2])!r} s, these parameters give {own!r} s")
        if not 0.0 < v[2] <= self.model.par["solver.max_step"]:
            raise ValueError(f"crane state: sub-step {float(v[2])!r} s outside (0, solver.max_step]")
        ref = v[3 + N_X + n_u:]
        if np.any(ref[N_Q:2 * N_Q] != 0.0):
            raise ValueError("crane state: the damping reference state has non-zero rates")
        self.set_state((v[0], v[3:3 + N_X], bool(v[1]), v[3 + N_X:3 + N_X + n_u], float(v[2]), ref))

    def serialize(self) -> bytes:
        """:meth:`state_vector` as little-endian float64 bytes (parsed back, never unpickled)."""
        return self.state_vector().astype("<f8").tobytes()

    def deserialize(self, data: bytes) -> None:
        if len(data) % 8:
            raise ValueError(f"crane state of {len(data)} bytes is not a whole number of float64")
        self.set_state_vector(np.frombuffer(data, dtype="<f8"))


_STOP_NAMES = {12: "luff angle", 13: "hook (two-blocking: the hook block reached the boom head)",
               15: "boom length"}
_TIPPED = OUT.stability_tipped
_AT_STOP = OUT.drive_at_end_stop
_TELE_CMD = INPUT_INDEX["telescope.speed_cmd"]
