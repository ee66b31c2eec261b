"""The crane's equations of motion evaluated numerically: x' = f(x, u).

State x = [q (18), qd (18), l_u, v_w, E_diss, E_in]: coordinates and rates in the
paper's order, the unstretched rope length and winch speed (elastic rope), and the
dissipated and input work accumulated since t = 0 (so the energy balance is exact to
solver accuracy). Smooth terms come from the generated kernels (sympy, Lagrange);
unilateral and drive forces from :mod:`truck_crane.forces`.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import forces as F
from .kernels import load_kernels
from .parameters import resolve_parameters, total_mass

N_Q = 18
N_X = 40
I_LU, I_VW, I_ED, I_EI = 36, 37, 38, 39
# generator indices (see derivation.kinematics.generators)
G_ORIGIN, G_TIP, G_LOAD, G_BOOM_MID = 0, 13, 14, 8
N_GEN = 15
GAP_MID = 0.25          # m, end gap of the retracted middle section (geometry constant)
ROPE_MIN, ROPE_MAX = 0.5, 80.0   # m, hook block at the head / rope fully paid out

KINEMATIC, FORCE, ELASTIC = 0, 1, 2
LOAD_COORDS = [9, 10, 13]       # load sway angles and tip-load distance


def kinematic_vector(v: dict, names: list[str]) -> np.ndarray:
    """Numeric values of the symbols the generated code reads, in their order."""
    tyres = v["support.mode"] == 1
    upper = upper_bodies(v)
    m_u = sum(m for m, _, _ in upper)
    s_u = sum(m * np.asarray(c) for m, c, _ in upper)
    k = {
        "xF": v["support.tyre_front_x"] if tyres else v["support.outrigger_front_x"],
        "xR": v["support.tyre_rear_x"] if tyres else v["support.outrigger_rear_x"],
        "bY": (v["support.tyre_track"] if tyres else v["support.outrigger_span"]) / 2,
        "h_ch": v["chassis.height"], "x_t": v["turntable.x"], "h_t": v["turntable.height"],
        "x_f": v["boom.foot_x"], "z_f": v["boom.foot_z"], "L0": v["boom.length_min"],
        "l_sec": v["boom.section_length"], "gap_mid": GAP_MID,
        "m_base": v["boom.base_mass"], "m_mid": v["boom.middle_mass"], "m_fly": v["boom.fly_mass"],
        "m_head": v["boom.head_mass"], "m_hook": v["load.hook_mass"],
        "m_u": m_u, "s_ux": s_u[0], "s_uy": s_u[1], "s_uz": s_u[2],
        "m_FB": v["chassis.front_beam_mass"], "m_RB": v["chassis.rear_beam_mass"],
        "m_LB": v["chassis.long_beam_mass"], "m_out": v["outrigger.mass"],
        "m_cab": v["chassis.cab_mass"], "x_cab": v["chassis.cab_x"], "y_cab": v["chassis.cab_y"],
        "z_cab": v["chassis.cab_z"], "m_cd": v["chassis.drive_mass"], "x_cd": v["chassis.drive_x"],
        "y_cd": v["chassis.drive_y"], "z_cd": v["chassis.drive_z"],
        "EI_F": v["chassis.front_beam_EI"], "EI_R": v["chassis.rear_beam_EI"],
        "EI_L": v["chassis.long_beam_EI"], "k_tor": v["chassis.torsion_stiffness"],
        "c14": v["bearing.stiffness"], "EI_v": v["boom.EI_vertical"], "EI_h": v["boom.EI_horizontal"],
        "g": v["environment.gravity"], "x_A": v["luff.cylinder_base_x"], "z_A": v["luff.cylinder_base_z"],
        "s_B": v["luff.cylinder_boom_s"], "d_B": v["luff.cylinder_boom_d"],
        "beta_ch": v["chassis.damping_beta"], "beta_b": v["boom.damping_beta"],
        "beta_14": v["bearing.damping_beta"], "c_cyl": v["luff.cylinder_damping"],
        "m_load": v["load.mass"],
    }
    return np.array([float(k[n]) for n in names])


def upper_bodies(v: dict) -> list[tuple[float, tuple, tuple]]:
    """(mass, centre in the upper frame, own second moments) of the upper structure."""
    cw = v["counterweight.mass"]
    return [
        (v["upper.cab_mass"], (v["upper.cab_x"], v["upper.cab_y"], v["upper.cab_z"]), (0, 0, 0)),
        (v["upper.drive_mass"], (v["upper.drive_x"], v["upper.drive_y"], v["upper.drive_z"]), (0, 0, 0)),
        (v["upper.stand_mass"], (v["upper.stand_x"], 0.0, v["upper.stand_z"]), (0, 0, 0)),
        (cw, (v["counterweight.x"], 0.0, v["counterweight.z"]),
         tuple(cw * v[f"counterweight.size_{a}"] ** 2 / 12 for a in "xyz")),
    ]


def upper_moment_matrix(v: dict) -> np.ndarray:
    """W (4x4) of the rigid upper structure over generators [origin, e1, e2, e3]."""
    W = np.zeros((4, 4))
    for m, c, theta in upper_bodies(v):
        c1 = np.array([1.0, *c])
        W += m * np.outer(c1, c1)
        W[1:, 1:] += np.diag(theta)
    return W


class Drives(NamedTuple):       # not a dataclass: importing dataclasses slows an FMU's start-up
    """Which coordinates are prescribed (kinematic) this run."""
    kinematic: np.ndarray       # indices into q
    free: np.ndarray


class CraneModel:
    """Right-hand side of the 18-coordinate crane for one parameter set.

    Parameters
    ----------
    overrides : dict, optional
        Parameter values by name on top of the AD-16 defaults; validated.
    backend : {"auto", "native", "python"}
        Which kernel implementation evaluates the generated equations.
    """

    def __init__(self, overrides: dict | None = None, backend: str = "auto"):
        self.par = v = resolve_parameters(overrides)
        self.eom = load_kernels(backend)
        self.backend = getattr(self.eom, "name", "python")
        # q8 of the static state without the load (the paper's zero of q8): set by the
        # simulator's initialization, read by the output boom.dip_vertical_paper
        self.q8_unloaded = 0.0
        # structural damping per mode (truck_crane.modal_damping), filled in place by the
        # simulator's initialization from the static state; the native stepper reads it
        self.C_modal = np.zeros((N_Q, N_Q))
        self.p = kinematic_vector(v, self.eom.P_NAMES)
        # constant mass matrix of the chassis grillage (its points move linearly in q)
        m_ch, _, J_ch = self.eom.chassis(np.zeros(N_Q), self.p)
        J2 = J_ch.reshape(-1, N_Q)
        self.M_chassis = J2.T @ (np.repeat(m_ch, 3)[:, None] * J2)
        W = np.zeros((N_GEN, N_GEN))
        W[:4, :4] = upper_moment_matrix(v)
        W[4:, 4:] = np.diag(self.eom.point_masses(self.p))
        self.W = W
        self.tyres = v["support.mode"] == 1
        if self.tyres:
            self.k_sup, self.c_sup = v["tyre.stiffness"], v["tyre.damping"]
        else:
            kg, ko = v["ground.stiffness"], v["outrigger.stiffness"]
            self.k_sup = 1.0 / (1.0 / kg + 1.0 / ko)          # ground and outrigger in series
            self.c_sup = self.k_sup**2 * (v["ground.damping"] / kg**2 + v["outrigger.damping"] / ko**2)
        self.m_hook_load = v["load.mass"] + v["load.hook_mass"]
        self.weight = total_mass(v) * v["environment.gravity"]
        self.weight_hook_load = self.m_hook_load * v["environment.gravity"]
        self.weight_self = self.weight - self.weight_hook_load
        self.hoist_mode = int(v["hoist.mode"])
        self.falls = int(v["hoist.falls"])
        self.drum = np.array([v["hoist.drum_x"], v["hoist.drum_y"], v["hoist.drum_z"]])
        self.ground_contact_z = v["load.ground_level"] + v["load.centre_height"]
        self.lead_ref = 0.0
        self.lead_ref = self.lead_length(self.start_coordinates())
        kin = []
        for idx, key in ((11, "slew.mode"), (12, "luff.mode"), (15, "telescope.mode")):
            if v[key] == KINEMATIC:
                kin.append(idx)
        if self.hoist_mode == KINEMATIC:
            kin.append(13)
        if not self.tyres or v["travel.mode"] == KINEMATIC:
            kin += [16, 17]                    # on outriggers the carrier is anchored
        self.drives = Drives(np.array(sorted(kin), dtype=int),
                             np.array([i for i in range(N_Q) if i not in kin], dtype=int))
        # a rigid rope gone slack: q13 leaves the winch's constraint and moves freely
        slack_kin = [i for i in kin if i != 13]
        self.drives_slack = Drives(np.array(sorted(slack_kin), dtype=int),
                                   np.array([i for i in range(N_Q) if i not in slack_kin], dtype=int))
        self.tau = v["drive.time_constant"]
        self.limits = {11: (-math.inf, math.inf), 12: (v["boom.angle_min"], v["boom.angle_max"]),
                       13: (ROPE_MIN, ROPE_MAX), 15: (v["boom.length_min"], v["boom.length_max"]),
                       16: (-math.inf, math.inf), 17: (-math.inf, math.inf)}
        self.accel = {11: v["slew.max_accel"], 12: v["luff.max_accel"], 13: v["hoist.max_accel"],
                      15: v["telescope.max_accel"], 16: v["travel.max_accel"], 17: v["travel.max_accel"]}

    # ------------------------------------------------------------------------------
    def start_coordinates(self) -> np.ndarray:
        """q with the drives at their start parameters and no elastic deformation."""
        v = self.par
        q = np.zeros(N_Q)
        q[11], q[12], q[15] = v["slew.angle_start"], v["luff.angle_start"], v["boom.length_start"]
        q[13] = v["hoist.rope_length_start"]
        return q

    def lead_length(self, q: np.ndarray) -> float:
        """Lead-line length tip -> winch drum at q (as ``lead``, without the gradient)."""
        r, _, _ = self.eom.generators(q, np.zeros(N_Q), self.p)
        dv = r[G_ORIGIN] + r[1:4].T @ self.drum - r[G_TIP]
        return math.sqrt(dv @ dv)

    def lead(self, r, J):
        """Lead line tip -> winch drum: length d and its gradient dd/dq."""
        R = r[1:4].T                                   # upper-frame axes as columns
        dv = r[G_ORIGIN] + R @ self.drum - r[G_TIP]
        d = math.sqrt(dv @ dv)
        J_d = J[G_ORIGIN] + np.tensordot(self.drum, J[1:4], axes=1)
        return d, (dv / d) @ (J_d - J[G_TIP])

    def rope(self, q13: float, qd13: float, l_u: float, v_w: float, d: float, dd_dt: float, u) -> tuple:
        """Rope force on the hook and its energy split: (F, stored, P_diss, P_in).

        The rope runs from the drum over the head sheave to n falls: its stretch is
        s = q13 + (d - d_ref)/n - l_u with d the lead-line length, so the line pull on
        the boom tip is part of one conservative rope spring.
        """
        v = self.par
        if self.hoist_mode == ELASTIC:
            k, dk = F.rope_stiffness(l_u, self.falls, v["hoist.rope_EA"], v["hoist.dead_length"])
            c = 2.0 * v["hoist.damping_ratio"] * math.sqrt(k * self.m_hook_load)
            s = q13 + (d - self.lead_ref) / self.falls - l_u
            sdot = qd13 + dd_dt / self.falls + v_w
            f, stored, p_d = F.unilateral_spring(s, sdot, k, c)
            p_in = f * v_w - 0.5 * dk * max(s, 0.0) ** 2 * v_w
            return f, stored, p_d, p_in
        if self.hoist_mode == FORCE:
            f = max(float(u[6]), 0.0)
            return f, 0.0, 0.0, -f * (qd13 + dd_dt / self.falls)
        return 0.0, 0.0, 0.0, 0.0          # kinematic: the rope force is a constraint reaction

    def evaluate(self, x: np.ndarray, u: np.ndarray, diagnostics: bool = False, slack: bool | None = None):
        """State derivative x' (and, if asked, a dict of output quantities).

        Rigid rope (``hoist.mode`` 0): taut, q13 follows the winch's paid-out length
        l_w = x[I_LU] and the rope force is the constraint reaction; slack, q13 is free
        (the load moves under gravity and the ground contact) while the winch pays out
        on. ``slack`` None: as :meth:`rope_stage` decides at x."""
        if self.hoist_mode == KINEMATIC:
            if slack is None:
                return self.rope_stage(x, u, diagnostics)[0]
            return self._evaluate(x, u, diagnostics, slack)[0]
        return self._evaluate(x, u, diagnostics, False)[0]

    def rope_stage(self, x: np.ndarray, u: np.ndarray, diagnostics: bool = False):
        """Rigid rope: (evaluate's result, slack) with the rope state decided at x: slack
        while the tip-load distance is short of the rope length or opening on it, or
        where the taut rope's reaction would push (a rope can only pull)."""
        if x[I_LU] - x[13] > 0.0 or -x[I_VW] - x[N_Q + 13] > 0.0:
            return self._evaluate(x, u, diagnostics, True)[0], True
        out, pull = self._evaluate(x, u, diagnostics, False)
        if pull >= 0.0:
            return out, False
        return self._evaluate(x, u, diagnostics, True)[0], True

    def _evaluate(self, x, u, diagnostics: bool, slack: bool):
        """(evaluate's result, the rigid rope's pull -reaction[13]; 0 if not taut)."""
        v = self.par
        q, qd = x[:N_Q], x[N_Q:2 * N_Q]
        l_u, v_w = x[I_LU], x[I_VW]
        eom = self.eom
        r, J, gam = eom.generators(q, qd, self.p)
        J2 = J.reshape(N_GEN, 3 * N_Q)
        WJ = (self.W @ J2).reshape(3 * N_GEN, N_Q)
        Jf = J.reshape(3 * N_GEN, N_Q)
        M = self.M_chassis + Jf.T @ WJ
        h = WJ.T @ gam.reshape(3 * N_GEN)
        V, dV = eom.potential(q, self.p)
        _, dPhi = eom.dissipation(q, qd, self.p)
        lc, dlc, _ = eom.cylinder(q, self.p)
        vel = (Jf @ qd).reshape(N_GEN, 3)
        if slack:       # the load off its rope carries no structural damping (q9, q10, q13)
            qd_s = qd.copy()
            qd_s[LOAD_COORDS] = 0.0
            Cqd = self.C_modal @ qd_s
            Cqd[LOAD_COORDS] = 0.0
        else:
            Cqd = self.C_modal @ qd
        Q = -dV - dPhi - Cqd
        p_diss = float(qd @ dPhi) + float(qd @ Cqd)
        p_in = 0.0
        stored = 0.0
        # supports S0..S3 (unilateral, paper's q0..q3)
        s_force = np.empty(4)
        for i in range(4):
            f, e, pd = F.unilateral_spring(q[i], qd[i], self.k_sup, self.c_sup)
            s_force[i] = f
            Q[i] -= f
            stored += e
            p_diss += pd
        # rope: falls between tip and load (q13) and the lead line tip -> drum
        if self.hoist_mode != KINEMATIC:
            d, dd = self.lead(r, J)
            f_rope, e, pd, pi = self.rope(q[13], qd[13], l_u, v_w, d, float(dd @ qd), u)
            Q[13] -= f_rope
            Q -= (f_rope / self.falls) * dd
        else:
            f_rope, e, pd, pi = 0.0, 0.0, 0.0, 0.0
        stored += e
        p_diss += pd
        p_in += pi
        # load on the ground: unilateral normal spring-damper with regularized friction
        zq = r[G_LOAD, 2]
        on_ground = zq < self.ground_contact_z
        if on_ground:
            vz = vel[G_LOAD, 2]
            fn, e, _ = F.unilateral_spring(self.ground_contact_z - zq, -vz,
                                           v["load.ground_stiffness"], v["load.ground_damping"])
            vx, vy = vel[G_LOAD, 0], vel[G_LOAD, 1]
            vh = math.sqrt(vx * vx + vy * vy + F.EPS_SLIDE**2)
            mu = v["load.friction_coefficient"] * fn / vh
            fvec = np.array([-mu * vx, -mu * vy, fn])
            Q += fvec @ J[G_LOAD]
            stored += e
            k_el = v["load.ground_stiffness"] * (self.ground_contact_z - zq)
            p_diss += -(fn - k_el) * vz + mu * (vx * vx + vy * vy)
        # wind on load and boom (optional extension)
        wind = float(u[13])
        if wind:
            pw = 0.5 * v["environment.air_density"] * wind * abs(wind)
            d = np.array([math.cos(v["wind.direction"]), math.sin(v["wind.direction"]), 0.0])
            qw = pw * (v["wind.load_area"] * (d @ J[G_LOAD]) + v["wind.boom_area"] * (d @ J[G_BOOM_MID]))
            Q += qw
            p_in += float(qw @ qd)
        # drive friction (both modes) and drive inputs (force modes)
        fr = np.zeros(N_Q)
        fr[11] = F.coulomb(qd[11], v["slew.friction_torque"], F.EPS_ROT) + v["slew.viscous"] * qd[11]
        fr[12] = F.coulomb(qd[12], v["luff.friction_torque"], F.EPS_ROT)
        fr[15] = F.coulomb(qd[15], v["telescope.friction_force"], F.EPS_LIN)
        if self.hoist_mode == FORCE:
            fr[13] = F.coulomb(qd[13], v["hoist.friction_force"], F.EPS_LIN)
        if self.tyres:
            # the weight the tyres carry: a load on the ground only through the rope
            f_carried = f_rope if self.hoist_mode != KINEMATIC else self.weight_hook_load
            f_roll = v["travel.rolling_resistance"] * self.carried_weight(bool(on_ground), f_carried)
            fr[16] = F.coulomb(qd[16], f_roll, F.EPS_LIN)
            fr[17] = F.coulomb(qd[17], f_roll, F.EPS_LIN)
        Q -= fr
        p_diss += float(fr @ qd)
        drive_in = np.zeros(N_Q)
        if v["slew.mode"] == FORCE:
            drive_in[11] = u[1]
        if v["luff.mode"] == FORCE:
            drive_in[12] = u[3] * dlc + u[4]
        if v["telescope.mode"] == FORCE:
            drive_in[15] = u[8]
        if self.tyres and v["travel.mode"] == FORCE:
            drive_in[16], drive_in[17] = u[11], u[12]
        Q += drive_in
        p_in += float(drive_in @ qd)
        # prescribed accelerations of kinematic drives; winch speed follower
        drives = self.drives_slack if slack else self.drives
        kin, free = drives.kinematic, drives.free
        a_kin = np.empty(len(kin))
        at_stop = False
        for j, i in enumerate(kin):
            cmd = self._command(i, u)
            lo, hi = self.limits[i]
            a_kin[j], stop = F.follower(cmd, q[i], qd[i], lo, hi, self.accel[i], self.tau)
            at_stop |= stop
        if self.hoist_mode != FORCE:
            # winch speed v_w > 0 hauls in: l_u' = -v_w, limits on l_u (rigid rope: the
            # paid-out length, which q13 follows while the rope is taut)
            a_w, stop = F.follower(-float(u[5]), l_u, -v_w, ROPE_MIN, ROPE_MAX, v["hoist.max_accel"], self.tau)
            a_w = -a_w
            at_stop |= stop
        else:
            a_w = 0.0
        f = Q - h
        qdd = np.empty(N_Q)
        qdd[kin] = a_kin
        M_ff = M[np.ix_(free, free)]
        rhs = f[free] - M[np.ix_(free, kin)] @ a_kin
        qdd[free] = np.linalg.solve(M_ff, rhs)
        lam = M[kin] @ qdd - f[kin]            # generalized forces the kinematic drives supply
        p_in += float(lam @ qd[kin])
        xdot = np.empty(N_X)
        xdot[:N_Q] = qd
        xdot[N_Q:2 * N_Q] = qdd
        xdot[I_LU] = -v_w
        xdot[I_VW] = a_w
        xdot[I_ED] = p_diss
        xdot[I_EI] = p_in
        reaction = np.zeros(N_Q)
        reaction[kin] = lam
        pull = -reaction[13] if self.hoist_mode == KINEMATIC else 0.0
        if not diagnostics:
            return xdot, pull
        drive = reaction + drive_in
        if self.hoist_mode == KINEMATIC:
            f_rope = pull if pull > 0.0 else 0.0   # 0 when slack; taut, the stage never pushes
        return (xdot, dict(
            M=M, V=V + stored, T=0.5 * float(qd @ M @ qd), support=s_force, rope=f_rope,
            r=r, vel=vel, lc=lc, dlc=dlc, drive=drive, on_ground=bool(on_ground),
            at_stop=at_stop, Q=Q, h=h)), pull

    def carried_weight(self, on_ground: bool, f_rope: float) -> float:
        """Weight the supports carry [N]: the crane's own, and the hook load's when it
        hangs; while the load touches the ground, only what the rope holds of it."""
        if not on_ground:
            return self.weight_self + self.weight_hook_load
        return self.weight_self + min(max(f_rope, 0.0), self.weight_hook_load)

    def _command(self, i: int, u) -> float:
        if i == 11:
            return float(u[0])
        if i == 12:
            return float(u[2])
        if i == 13:
            return -float(u[5])                # positive hoist command shortens q13
        if i == 15:
            return float(u[7])
        if not self.tyres:
            return 0.0
        return float(u[9] if i == 16 else u[10])
