"""Variable table of the LuffHydraulics FMU.

Parameter start values come from :class:`crane_parts.luff_hydraulics.LuffHydraulicsParameters`,
so the model defaults and the FMU defaults cannot drift apart.
"""
from __future__ import annotations

from crane_parts.luff_hydraulics import LuffHydraulicsParameters

from ..variables import VariableTable, real_input, real_output, real_parameter

_D = LuffHydraulicsParameters()

#: FMU parameter name -> (LuffHydraulicsParameters field, unit, min, max, description)
PARAMETERS = {
    "cylinder.bore_diameter": ("bore_diameter", "m", 0.02, 1.0, "Piston (bore) diameter."),
    "cylinder.rod_diameter": ("rod_diameter", "m", 0.01, 1.0, "Piston rod diameter."),
    "cylinder.stroke": ("stroke", "m", 0.1, 10.0, "Usable piston stroke."),
    "cylinder.retracted_length": ("retracted_length", "m", 0.1, 20.0,
                                  "Pin-to-pin cylinder length at zero stroke."),
    "cylinder.min_dead_length": ("min_dead_length", "m", 0.0, 5.0,
                                 "Shortest retracted length minus stroke of a single-stage cylinder (piston, "
                                 "gland, eyes); a shorter one is refused."),
    "cylinder.viscous_friction": ("viscous_friction", "N.s/m", 0.0, 1e8, "Viscous friction coefficient."),
    "cylinder.coulomb_friction": ("coulomb_friction", "N", 0.0, 1e7,
                                  "Coulomb (seal) friction force, about 1-3 % of the largest cylinder force."),
    "cylinder.friction_velocity": ("friction_velocity", "m/s", 1e-6, 1.0,
                                   "Velocity scale of the tanh regularization of Coulomb friction."),
    "cylinder.initial_force": ("initial_force", "N", -1e7, 1e7,
                               "Cylinder force held at start (sets the initial chamber pressures)."),
    "cylinder.port_area": ("port_area", "m2", 1e-6, 1e-2, "Flow area of a cylinder port (outside the cushions)."),
    "cushion.length": ("cushion_length", "m", 1e-3, 0.5,
                       "Stroke over which an end cushion throttles the flow out of the emptying chamber."),
    "cushion.area": ("cushion_area", "m2", 1e-8, 1e-2, "Outlet area of the emptying chamber at the stroke end."),
    "chamber.dead_volume_a": ("dead_volume_a", "m3", 1e-6, 1.0,
                              "Bore-side volume at zero stroke, with the cylinder-mounted counterbalance valve."),
    "chamber.dead_volume_b": ("dead_volume_b", "m3", 1e-6, 1.0,
                              "Rod-side volume at full stroke, with the hose to valve port B."),
    "line.volume_a": ("line_volume_a", "m3", 1e-6, 1.0,
                      "Volume of line A, the hose from valve port A to the counterbalance valve."),
    "pump.line_volume": ("pump_line_volume", "m3", 1e-6, 1.0, "Volume of the pump line to valve port P."),
    "pump.max_flow": ("pump_max_flow", "m3/s", 1e-6, 0.1, "Largest pump delivery (1.667e-3 m3/s = 100 L/min)."),
    "pump.pressure_setting": ("pump_pressure", "Pa", 1e5, 1e8,
                              "Pressure-compensator setting (gauge): the pump delivers less above it."),
    "pump.regulator_band": ("pump_regulator_band", "Pa", 1e3, 1e7,
                            "Pressure below the setting over which the delivery falls from the largest to zero."),
    "tank.pressure": ("tank_pressure", "Pa", 0.0, 1e7, "Tank (return) line pressure (gauge)."),
    "ambient.pressure": ("ambient_pressure", "Pa", 5e4, 1.2e5, "Ambient pressure (absolute): gauge zero."),
    "relief.pressure": ("relief_pressure", "Pa", 1e5, 1e8, "Cracking pressure of the port relief valves (gauge)."),
    "relief.conductance": ("relief_conductance", "m3/(s.Pa)", 1e-12, 1e-6,
                           "Flow conductance of the relief and anti-cavitation valves."),
    "oil.bulk_modulus": ("bulk_modulus", "Pa", 1e7, 1e10,
                         "Bulk modulus of the oil with the compliance of hoses and cylinder walls, without air "
                         "(pure mineral oil about 1.5e9)."),
    "oil.air_fraction": ("air_fraction", "1", 0.0, 0.2, "Entrained air, volume fraction at ambient pressure."),
    "oil.air_exponent": ("air_exponent", "1", 1.0, 1.67,
                         "Polytropic exponent of the entrained air (1 isothermal, 1.4 adiabatic)."),
    "oil.vapour_pressure": ("vapour_pressure", "Pa", 1.0, 5e4,
                            "Absolute pressure at which the oil cavitates: no volume goes below it."),
    "oil.density": ("oil_density", "kg/m3", 500.0, 1500.0, "Oil density."),
    "valve.discharge_coefficient": ("discharge_coefficient", "1", 0.1, 1.0, "Orifice discharge coefficient."),
    "valve.max_area": ("valve_max_area", "m2", 1e-8, 1e-2, "Orifice area of one land at full spool opening."),
    "valve.overlap": ("valve_overlap", "1", 0.0, 0.5,
                      "Spool overlap as a fraction of full stroke (ports blocked inside it)."),
    "valve.time_constant": ("valve_time_constant", "s", 1e-4, 10.0, "Time constant of the spool lag."),
    "valve.transition_pressure": ("transition_pressure", "Pa", 1.0, 1e7,
                                  "Pressure drop below which the orifice flows are regularized (laminar)."),
    "valve.return_area_ratio": ("valve_return_ratio", "1", 0.5, 5.0,
                                "Area of the return lands (A->T, B->T) over that of the supply lands (P->A, P->B)."),
    "valve.neutral_area": ("valve_neutral_area", "m2", 0.0, 1e-2,
                           "Area of A->T and of B->T with the spool centred (vents the counterbalance pilot), "
                           "closing by the overlap's edge."),
    "valve.leakage_conductance": ("valve_leakage", "m3/(s.Pa)", 0.0, 1e-10,
                                  "Leakage to tank of the blocked port P, and of ports A and B in the overlap."),
    "counterbalance.pilot_ratio": ("cbv_pilot_ratio", "1", 1.0, 20.0,
                                   "Pilot area ratio of the counterbalance valve (pilot from port B)."),
    "counterbalance.setting": ("cbv_setting", "Pa", 1e5, 1e8,
                               "Counterbalance valve opening pressure without pilot (gauge), about 1.3 x the "
                               "largest load-holding pressure."),
    "counterbalance.opening_pressure": ("cbv_opening_pressure", "Pa", 1e3, 1e8,
                                        "Rise of bore-side pressure + pilot ratio x pilot pressure above the "
                                        "setting to full opening."),
    "counterbalance.pilot_time": ("cbv_pilot_time", "s", 1e-3, 1.0,
                                  "Time constant of the pilot pressure behind its damping orifice."),
    "counterbalance.max_area": ("cbv_max_area", "m2", 1e-8, 1e-2,
                                "Flow area of the fully open counterbalance valve."),
    "counterbalance.check_area": ("cbv_check_area", "m2", 1e-8, 1e-2,
                                  "Flow area of its check valve (free flow into the bore side)."),
    "counterbalance.check_pressure": ("cbv_check_pressure", "Pa", 1e3, 1e7,
                                      "Pressure drop at which the check valve is fully open."),
    "counterbalance.leakage_conductance": ("cbv_leakage", "m3/(s.Pa)", 0.0, 1e-12,
                                           "Seat leakage of the closed counterbalance valve."),
    "fault.break_area": ("break_area", "m2", 1e-8, 1e-2,
                         "Opening of each broken line to ambient at fault.line_break = 1."),
    "coupling.impedance": ("coupling_impedance", "N.s/m", 0.0, 1e9,
                           "Damping the mechanical model applies at the cylinder within its step (TruckCrane: "
                           "luff.cylinder_damping); coupling.force adds it back at the input velocity."),
    "solver.max_substep": ("max_substep", "s", 1e-6, 0.1, "Largest internal sub-step of the pressure integration."),
}

TABLE = VariableTable([
    real_input("cylinder.position", "m", "Pin-to-pin cylinder length (crane output luff.cylinder_length).",
               _D.retracted_length + 0.5 * _D.stroke),
    real_input("cylinder.velocity", "m/s", "Rate of the cylinder length (crane output luff.cylinder_velocity).", 0.0),
    real_input("valve.command", "1", "Valve spool command, -1 full retract .. +1 full extend.", 0.0,
               min=-1.0, max=1.0),
    real_input("fault.line_break", "1", "Both lines between valve and cylinder broken open to ambient: 0 intact, "
               "1 open by fault.break_area.", 0.0, min=0.0, max=1.0),
    real_output("cylinder.force", "N", "Cylinder force, positive pushing out.",
                start=_D.initial_force),
    real_output("coupling.force", "N", "cylinder.force + coupling.impedance x cylinder.velocity: the crane input "
                "luff.cylinder_force of a crane that damps with luff.cylinder_damping = coupling.impedance.",
                start=_D.initial_force),
    real_output("chamber.pressure_a", "Pa", "Bore-side chamber pressure (gauge)."),
    real_output("chamber.pressure_b", "Pa", "Rod-side chamber pressure (gauge)."),
    real_output("line.pressure_a", "Pa", "Pressure in line A, between valve and counterbalance valve (gauge)."),
    real_output("pump.pressure", "Pa", "Pump line pressure (gauge)."),
    real_output("pump.flow", "m3/s", "Pump delivery."),
    real_output("pump.power", "W", "Hydraulic power the pump delivers (pump pressure x delivery)."),
    real_output("valve.flow", "m3/s", "Flow from valve port A into line A (negative: out of it)."),
    real_output("valve.spool", "1", "Spool position, normalized to [-1, 1]."),
    real_output("counterbalance.opening", "1", "Counterbalance valve opening, 0 closed .. 1 fully open."),
    *[real_parameter(name, unit, text, getattr(_D, fld), lo, hi)
      for name, (fld, unit, lo, hi, text) in PARAMETERS.items()],
])
