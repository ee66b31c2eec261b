"""The standard scenarios: the paper's lift-off cases and typical crane work cycles."""
from __future__ import annotations

import math

from .api import Profile, Scenario
from .parameters import NO_GROUND

HOIST_SPEED = 0.25          # m/s, rated hoist speed of the Table 1 lifts
HOIST_START, HOIST_STOP = 0.5, 4.0


def table1_case(case: int, duration: float = 10.0, **overrides) -> Scenario:
    """Lift of a 3 t load at slew 0 (paper Table 1): hoisting at 0.25 m/s from 0.5 s to 4 s.

    case 1: load hanging, rope force = weight; case 2: load on the ground with
    ``load.initial_rope_force`` in the rope; case 3: load on the ground, rope slack.
    """
    if case not in (1, 2, 3):
        raise ValueError(f"lift case {case!r} is not 1, 2 or 3")
    params = {"load.lift_case": case, "load.mass": 3000.0, "slew.angle_start": 0.0}
    params.update(overrides)
    return Scenario(f"table1_case{case}", params,
                    {"hoist.speed_cmd": Profile.pulse(HOIST_START, HOIST_STOP, HOIST_SPEED)},
                    duration=duration, output_interval=0.01,
                    description=f"Paper Table 1, lift case {case}: 3 t, slew 0, hoist 0.25 m/s")


# The paper's run (Table 1), as the paper computed it: rigid rope, hoist started as a
# velocity step at t = 0 (its assumed q13(t), every velocity zero at t = 0). The paper
# does not state the hoist speed; PAPER_HOIST_SPEED is fitted on case I together with
# the boom and bearing stiffnesses (truck_crane.calibration).
PAPER_HOIST_SPEED = 0.637   # m/s, calibrated, an effective value of the paper's start (calibration.py)
PAPER_DURATION = 5.0        # s: the winch runs throughout (3.4 s of drive operation in the text)
PAPER_STEP_TIME = 0.005     # s: drive.time_constant of the paper runs; with hoist.max_accel
                            # 100 m/s2 the winch is within 1 % of its speed after about 25 ms, a step
                            # against the 0.8 Hz and 3.7 Hz modes that Table 1 shows
PAPER_GROUND_Z = 0.0        # m: the site level on which the paper's load lies at t = 0
# The paper's q11 = 0 in the model's frame: the boom over the right side of the carrier
# (over S1, S3), 90 deg from the model's slew 0 (boom over the rear). The paper's text
# does not fix its slew 0 (its Fig. 1 does); this is the reading its non-fitted numbers
# select: support minima, q7 and no lift-off in case II (validation report, "The
# paper's slew 0 and support numbering").
PAPER_SLEW = math.pi / 2    # rad, slew.angle_start of the paper runs


def paper_rope_length(params: dict) -> float:
    """q13(0) of a paper run, to the mm: the height of the static boom tip above the
    centre of the load lying on the ground. Both of the paper's runs lift the load
    "from the ground" ("in that case, the load lies on the ground"); the tip is that of
    the run's own start, loaded (case I) or unloaded (case II, lift case 4)."""
    from .model import CraneModel
    from .native import NativeStepper
    from .statics import initial_state
    model = CraneModel(params)
    stepper = NativeStepper.for_model(model)
    evaluate = stepper.evaluate if stepper is not None else model.evaluate
    x, u = initial_state(model, evaluate)
    _, d = evaluate(x, u, diagnostics=True)
    tip_z = float(d["r"][13, 2])        # the tip's height does not depend on q13 (rigid rope)
    return round(tip_z - PAPER_GROUND_Z - model.par["load.centre_height"], 3)


def paper_case(case: int, hoist_speed: float | None = None, duration: float = PAPER_DURATION,
               **overrides) -> Scenario:
    """The paper's Table 1 runs on the paper's own terms: 3 t at the paper's slew 0
    (``PAPER_SLEW``: the boom over the right side of the carrier), rigid rope
    (``hoist.mode`` 0), the winch started as a velocity step at t = 0 and running on,
    the load lifted from where it lies on the ground (``paper_rope_length``) with no
    ground force acting on it afterwards (the paper's eq. 12 has none: the contact is
    taken out, ``load.ground_level`` = NO_GROUND).

    case 1 (paper curve I, rope tight): the load hangs in static equilibrium
    (``load.lift_case`` 1). case 2 (paper curve II, rope not tight): an impact load
    (``load.lift_case`` 4), the crane starts in its static state without the load and
    the load acts from t = 0. Compare q8 through ``boom.dip_vertical_paper`` (from the
    unloaded boom, as the paper measures it); q14 is absolute in both.
    """
    if case not in (1, 2):
        raise ValueError(f"paper case {case!r} is not 1 (rope tight) or 2 (impact load)")
    v = PAPER_HOIST_SPEED if hoist_speed is None else float(hoist_speed)
    params = {"load.lift_case": 1 if case == 1 else 4, "load.mass": 3000.0, "slew.angle_start": PAPER_SLEW,
              "hoist.mode": 0, "hoist.max_accel": 100.0, "drive.time_constant": PAPER_STEP_TIME,
              "load.ground_level": NO_GROUND}
    params.update(overrides)
    if "hoist.rope_length_start" not in overrides:
        params["hoist.rope_length_start"] = paper_rope_length(params)
    label = "I, rope tight" if case == 1 else "II, impact load"
    return Scenario(f"paper_case{case}", params, {"hoist.speed_cmd": v},
                    duration=duration, output_interval=0.01,
                    description=f"Paper Table 1, case {label}: 3 t, paper's slew 0 (boom over the right side), rigid rope, "
                                f"hoist velocity step to {v:g} m/s at t = 0")


def slew_90(duration: float = 30.0) -> Scenario:
    """Slew 90 degrees with a hanging 3 t load at 1.5 rpm, then let the load swing."""
    w = 1.5 * 2 * math.pi / 60          # rad/s
    t_run = (math.pi / 2) / w
    return Scenario("slew_90", {"load.mass": 3000.0},
                    {"slew.speed_cmd": Profile.pulse(1.0, 1.0 + t_run, w, ramp=0.05)},
                    duration=duration, output_interval=0.01,
                    description="Slew 90 deg at 1.5 rpm with a hanging 3 t load")


def luff_and_telescope(duration: float = 30.0) -> Scenario:
    """Luff down 10 degrees, then telescope out 3 m, with 2 t on the hook."""
    return Scenario("luff_and_telescope", {"load.mass": 2000.0, "boom.length_start": 10.0},
                    {"luff.speed_cmd": Profile.pulse(1.0, 1.0 + math.radians(10) / 0.03, -0.03, ramp=0.1),
                     "telescope.speed_cmd": Profile.pulse(10.0, 20.0, 0.3, ramp=0.1)},
                    duration=duration, output_interval=0.01,
                    description="Luffing down 10 deg at 0.03 rad/s, then telescoping out 3 m, 2 t load")


def pick_and_carry(duration: float = 30.0) -> Scenario:
    """On tyres: lift 2 t over the front, then drive forward 10 m at 1 m/s and stop."""
    return Scenario("pick_and_carry",
                    {"support.mode": 1, "load.mass": 2000.0, "slew.angle_start": math.pi,
                     "luff.angle_start": math.radians(60), "boom.length_start": 9.0,
                     "hoist.rope_length_start": 4.0},
                    {"travel.speed_cmd_x": Profile.pulse(2.0, 12.0, 1.0, ramp=2.0)},
                    duration=duration, output_interval=0.01,
                    description="Pick and carry on tyres: 2 t over the front, 10 m at 1 m/s")


def overload_liftoff(duration: float = 20.0) -> Scenario:
    """Luff a 9 t load, hanging 0.3 m above the ground, down over the rear: past the
    tipping radius the front supports lift off and the crane tilts until the load sets
    down on the ground."""
    return Scenario("overload_liftoff",
                    {"load.mass": 9000.0, "luff.angle_start": math.radians(62),
                     "hoist.rope_length_start": 12.59},
                    {"luff.speed_cmd": Profile.pulse(1.0, 11.0, -0.02, ramp=0.2)},
                    duration=duration, output_interval=0.01,
                    description="Overload: 9 t luffed down at 0.02 rad/s until the front supports "
                                "lift off and the load sets down")


ALL = {"paper_case1": lambda: paper_case(1), "paper_case2": lambda: paper_case(2),
       "table1_case1": lambda: table1_case(1), "table1_case2": lambda: table1_case(2),
       "table1_case3": lambda: table1_case(3), "slew_90": slew_90,
       "luff_and_telescope": luff_and_telescope, "pick_and_carry": pick_and_carry,
       "overload_liftoff": overload_liftoff}
