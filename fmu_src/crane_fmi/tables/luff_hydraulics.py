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
    "cylinder.viscous_friction": ("viscous_friction", "N.s/m", 0.0, 1e8, "Viscous friction coefficient."),
    "cylinder.coulomb_friction": ("coulomb_friction", "N", 0.0, 1e7, "Coulomb (dry) friction force."),
    "cylinder.friction_velocity": ("friction_velocity", "m/s", 1e-6, 1.0,
                                   "Velocity scale of the tanh regularization of Coulomb friction."),
    "cylinder.initial_force": ("initial_force", "N", -1e7, 1e7,
                               "Cylinder force held at start (sets the initial chamber pressures)."),
    "chamber.dead_volume_a": ("dead_volume_a", "m3", 1e-6, 1.0, "Dead volume of the bore side incl. hoses."),
    "chamber.dead_volume_b": ("dead_volume_b", "m3", 1e-6, 1.0, "Dead volume of the rod side incl. hoses."),
    "supply.pressure": ("supply_pressure", "Pa", 1e5, 1e8, "Pump supply pressure (gauge)."),
    "tank.pressure": ("tank_pressure", "Pa", 0.0, 1e7, "Tank (return) pressure (gauge)."),
    "relief.pressure": ("relief_pressure", "Pa", 1e5, 1e8, "Cracking pressure of the chamber relief valves."),
    "relief.conductance": ("relief_conductance", "m3/(s.Pa)", 1e-12, 1e-6,
                           "Flow conductance of relief and anti-cavitation valves."),
    "oil.bulk_modulus": ("bulk_modulus", "Pa", 1e7, 1e10, "Effective bulk modulus of oil, hoses and air."),
    "oil.density": ("oil_density", "kg/m3", 500.0, 1500.0, "Oil density."),
    "valve.discharge_coefficient": ("discharge_coefficient", "1", 0.1, 1.0, "Orifice discharge coefficient."),
    "valve.max_area": ("valve_max_area", "m2", 1e-8, 1e-2, "Orifice area of one land at full spool opening."),
    "valve.overlap": ("valve_overlap", "1", 0.0, 0.5,
                      "Spool overlap as a fraction of full stroke (ports blocked inside it)."),
    "valve.time_constant": ("valve_time_constant", "s", 1e-4, 10.0, "Time constant of the spool lag."),
    "valve.transition_pressure": ("transition_pressure", "Pa", 1.0, 1e7,
                                  "Pressure drop below which the orifice flow is regularized (laminar)."),
    "holding.leakage_conductance": ("leakage_conductance", "m3/(s.Pa)", 0.0, 1e-9,
                                    "Leakage of each chamber to tank past the blocked load-holding valves."),
    "solver.max_substep": ("max_substep", "s", 1e-6, 0.1, "Largest internal sub-step of the pressure integration."),
}

TABLE = VariableTable([
    real_input("cylinder.position", "m", "Pin-to-pin cylinder length (crane output luff.cylinder_length).",
               _D.retracted_length + 0.5 * _D.stroke),
    real_input("cylinder.velocity", "m/s", "Rate of the cylinder length (crane output luff.cylinder_velocity).", 0.0),
    real_input("valve.command", "1", "Valve spool command, -1 full retract .. +1 full extend.", 0.0,
               min=-1.0, max=1.0),
    real_output("cylinder.force", "N", "Cylinder force, positive pushing out (crane input luff.cylinder_force).",
                start=_D.initial_force),
    real_output("chamber.pressure_a", "Pa", "Bore-side chamber pressure (gauge)."),
    real_output("chamber.pressure_b", "Pa", "Rod-side chamber pressure (gauge)."),
    real_output("valve.flow", "m3/s", "Flow from the valve into the bore-side chamber (negative: out of it)."),
    real_output("valve.spool", "1", "Spool position, normalized to [-1, 1]."),
    *[real_parameter(name, unit, text, getattr(_D, fld), lo, hi)
      for name, (fld, unit, lo, hi, text) in PARAMETERS.items()],
])
