"""The standalone (C) TruckCrane FMU against its pythonfmu flavour: every shipped scenario
and random parameter/input sets (support, drive and hoist modes, lift cases 1-4, 0.5-2 s
of random input steps), both flavours through fmpy's FMU2Slave in subprocesses
(tests/standalone_truck_crane_driver.py), the same calls in the same order.

Statuses and messages: the same, the standalone flavour answering fmi2Error where the
Python slave logs an error and pythonfmu answers fmi2OK / fmi2Discard (the standard's
status against pythonfmu's failed-state convention; standalone_truck_crane_lib.
effective_status); messages compared after the instance-name prefix, pythonfmu's as the
layer logs them (control characters as '?').

Outputs: within 1e-9 of each quantity's scale (standalone_truck_crane_lib.scales). Where
a run is sensitive to round-off in its start, no second implementation can follow the
first to 1e-9: the modal damping matrix of a near-degenerate cluster of modes moves by
up to 1e-9 of its largest entry when the static start moves by a few units in the last
place (tests/test_native_start.py), and the C start and the Python start differ by that
much. The Python reference started from the C's static start deviates from itself by as
much as the flavours do (measured: 1.6e-9 .. 3.2e-7 in the cases over 1e-9). There the
test holds the flavours to the run's own round-off sensitivity: twins of the standalone
run whose start positions are moved by -2 .. 2 ulp (eight seeds, through an FMU state)
must deviate at least 1/TWIN_FACTOR as much as the flavours do. In the 1,000 sets of
bench/bench_standalone_truck_crane_equivalence.py 7.7 % are over 1e-9; the worst signal
of such a set is the rate of a soft mode (qd[0..8], qd[13], qd[14]: 66 of 77) or the
slew drive torque that follows one (8), or, in a run that tips over or swings wildly,
anything (the twins then deviate as much).
"""
from standalone_truck_crane_lib import (INSTANCE, TOLERANCE, case_mismatches, compare_calls, crane_fmus,  # noqa
                                        deviations, family_table, flavour_dirs, judge_outputs,
                                        logged_sub_step_warnings, random_cases, run_cases, scenario_cases,
                                        sub_step_warnings)

#: random sets in this test (bench/bench_standalone_truck_crane.py runs 1,000 and more)
RANDOM_CASES = 120
#: flavour deviation / twin deviation where a run is over TOLERANCE: the same order of
#: magnitude (1,000 sets of the bench: median 0.5, at most 3.9; a twin's own deviation
#: varies over orders of magnitude from seed to seed)
TWIN_FACTOR = 10.0


def _mismatches(recs):
    return [m for p, s in zip(recs["pythonfmu"], recs["standalone"]) for m in compare_calls(p, s, INSTANCE)]


def test_every_shipped_scenario_gives_the_same_statuses_messages_and_outputs(crane_fmus, tmp_path):
    cases = scenario_cases()
    assert len(cases) == 9
    recs, outputs = run_cases(crane_fmus, cases, tmp_path)
    mismatches = _mismatches(recs)
    assert not mismatches, f"{len(mismatches)} differences, first: " + "\n".join(mismatches[:3])
    worst, rows, nan_differ = deviations(outputs["pythonfmu"], outputs["standalone"])
    table = family_table(worst)
    print(f"\nshipped scenarios: {len(cases)} runs, {rows} output rows; worst deviation over scale per family: "
          + ", ".join(f"{f} {w:.2g} ({s})" for f, w, s in table))
    assert nan_differ == 0 and rows == sum(len(c["steps"]) + 1 for c in cases)
    assert worst.max() <= TOLERANCE, table
    # every step of every scenario ran (no refusal)
    assert all(c[1] == 0 for r in recs["standalone"] for c in r["calls"])


def test_random_parameter_and_input_sets_give_the_same_statuses_messages_and_outputs(crane_fmus, tmp_path):
    cases = random_cases(RANDOM_CASES)
    recs, outputs = run_cases(crane_fmus, cases, tmp_path)
    mismatches, round_off = case_mismatches(cases, recs)
    worst, over, beyond = judge_outputs(crane_fmus["standalone"], cases, outputs, tmp_path, TWIN_FACTOR)
    assert not mismatches, f"{len(mismatches)} differences, first: " + "\n".join(mismatches[:3])
    # a start the statics refuse either way, whose refusal (no equilibrium, or the load
    # below the ground) the Python reference itself changes within 4 ulp: none in
    # 1,000 sets of the bench, at most a few
    assert len(round_off) <= 0.02 * len(cases), round_off
    assert sub_step_warnings(recs["standalone"]) == logged_sub_step_warnings(recs["stderr"]["pythonfmu"])
    table = family_table(worst)
    print(f"\n{len(cases)} random sets: worst deviation over scale per family: "
          + ", ".join(f"{f} {w:.2g} ({s})" for f, w, s in table)
          + f"; {len(over)} sets over {TOLERANCE:g}, flavour/twin at most "
          + (f"{max(d / t for _, d, t in over):.2g}" if over else "-")
          + f"; refused starts whose refusal is round-off in the reference: {round_off or 'none'}")
    assert not beyond, beyond
    assert len(over) <= 0.2 * len(cases), over
    # the sets reach what they are for: refused parameters, refused steps (tipping), end
    # stops, both support and all hoist modes and all lift cases running
    messages = [m for r in recs["standalone"] for c in r["calls"] for _, m in c[2]]
    assert sum("is outside the allowed range" in m for m in messages) >= 3
    assert any("end stop" in m for m in messages)
    assert any("tipped over" in m for m in messages)
    ran = [c for c, r in zip(cases, recs["standalone"]) if all(call[1] <= 1 for call in r["calls"])]
    assert {(c["parameters"]["support.mode"], c["parameters"]["hoist.mode"]) for c in ran} == {
        (s, h) for s in (0, 1) for h in (0, 1, 2)}
    assert {c["parameters"]["load.lift_case"] for c in ran} == {1, 2, 3, 4}
    assert len(ran) > 0.6 * len(cases)


#: starts the crane refuses in its statics: a load under the ground (ParameterError of the
#: rope length, which only the statics can judge) and one that tips the crane over the
#: side; and one it warns about (a stiff chassis beam: a tiny RK4 sub-step)
STARTS = {"load_below_ground": {"hoist.rope_length_start": 30.0},
          "no_equilibrium": {"load.mass": 8000.0, "luff.angle_start": 0.6, "boom.length_start": 14.0,
                             "hoist.rope_length_start": 1.0, "slew.angle_start": 1.5708},
          "tiny_sub_step": {"boom.EI_vertical": 1e12, "chassis.front_beam_EI": 1e13}}


def test_refused_and_warned_starts_say_what_the_pythonfmu_flavour_says(crane_fmus, tmp_path):
    cases = [{"name": k, "parameters": p, "steps": [[0.01, {}]]} for k, p in STARTS.items()]
    recs, _ = run_cases(crane_fmus, cases, tmp_path)
    assert not _mismatches(recs), _mismatches(recs)
    exits = {r["case"]: next(c for c in r["calls"] if c[0] == "fmi2ExitInitializationMode") for r in recs["standalone"]}
    assert exits["load_below_ground"][1] == 3 and exits["load_below_ground"][2][0][1].startswith(
        f"{INSTANCE}: initialization failed: ParameterError: parameter hoist.rope_length_start = 30.0 is outside")
    assert exits["no_equilibrium"][1] == 3 and exits["no_equilibrium"][2][0][1].startswith(
        f"{INSTANCE}: initialization failed: EquilibriumError: no static equilibrium found")
    # the tiny sub-step's warning: in the host's log (standalone), on stderr (pythonfmu:
    # truck_crane.substep logs it with Python's logging)
    warned = sub_step_warnings(recs["standalone"])
    assert exits["tiny_sub_step"][1] == 0 and warned == [
        "chassis.front_beam_EI = 1e+13 forces an RK4 sub-step of 0.021 ms (47726 sub-steps per second of "
        "simulated time); the run will be slow"]
    assert logged_sub_step_warnings(recs["stderr"]["pythonfmu"]) == warned
