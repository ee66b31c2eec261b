"""The standalone TruckCrane against its pythonfmu flavour on many random parameter/input
sets (tests/test_standalone_truck_crane_equivalence.py runs 120 of them; this runs 1,000
and more): both flavours through fmpy's FMU2Slave in subprocesses, the same rule as the
test (statuses, messages, outputs within 1e-9 of each quantity's scale, or within
TWIN_FACTOR x what a -2..2 ulp move of the standalone's own start gives). Prints the
figures; exit status 1 if the rule is broken.

    python bench/bench_standalone_truck_crane_equivalence.py [--cases 1000] [--seed S]
        [--dist DIR]        # DIR/TruckCrane.fmu and DIR/standalone/TruckCrane.fmu
                            # (default: build both into a temporary folder)
"""
from __future__ import annotations

import argparse
import collections
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "fmu_src"))
sys.path.insert(0, str(ROOT / "tests"))

import standalone_truck_crane_lib as lib  # noqa: E402

TWIN_FACTOR = 10.0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=1000)
    p.add_argument("--seed", type=int, default=20261224)
    p.add_argument("--dist", help="folder with TruckCrane.fmu and standalone/TruckCrane.fmu")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_sa_tc_") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        if args.dist:
            dirs = {"pythonfmu": Path(args.dist), "standalone": Path(args.dist) / "standalone"}
        else:
            dirs = lib.build_flavours(tmp)
            print(f"built both flavours in {time.perf_counter() - t0:.1f} s")
        fmus = {f: dirs[f] / "TruckCrane.fmu" for f in lib.FLAVOURS}
        cases = lib.random_cases(args.cases, args.seed)
        t1 = time.perf_counter()
        recs, outputs = lib.run_cases(fmus, cases, tmp)
        t2 = time.perf_counter()
        mismatches, round_off = lib.case_mismatches(cases, recs)
        worst, over, beyond = lib.judge_outputs(fmus["standalone"], cases, outputs, tmp, TWIN_FACTOR)
        t3 = time.perf_counter()
    steps = sum(len(c["steps"]) for c in cases)
    outcome = collections.Counter()
    for r in recs["standalone"]:
        bad = next((c for c in r["calls"] if c[1] > 1), None)
        outcome["ran to the end" if bad is None else
                "refused at initialization" if bad[0] == "fmi2ExitInitializationMode" else f"refused in {bad[0]}"] += 1
    print(f"{len(cases)} random sets (seed {args.seed}), {steps} communication steps: both flavours "
          f"{t2 - t1:.1f} s, twins of the {len(over)} sets over {lib.TOLERANCE:g} {t3 - t2:.1f} s")
    print("  outcomes: " + ", ".join(f"{k} {v}" for k, v in outcome.most_common()))
    print(f"  calls whose status or messages differ: {len(mismatches)}; refused starts whose refusal (no "
          f"equilibrium / load below the ground) the Python reference changes within 4 ulp: {round_off or 'none'}")
    for m in mismatches[:5]:
        print("    " + m[:400])
    print("  worst deviation over scale per family:")
    for family, value, signal in lib.family_table(worst):
        print(f"    {family:28s} {value:9.2g}  ({signal})")
    from truck_crane.signals import OUTPUTS
    over_signals = sorted((OUTPUTS[i].name for i in range(len(OUTPUTS)) if worst[i] > lib.TOLERANCE))
    print(f"  signals over {lib.TOLERANCE:g} in some set: {', '.join(over_signals) or '-'}")
    if over:
        by_signal = collections.Counter()
        for i, o in enumerate(outputs["standalone"]):
            if cases[i]["name"] in {n for n, _, _ in over}:
                w = lib.deviations([outputs["pythonfmu"][i]], [o])[0]
                by_signal[OUTPUTS[int(w.argmax())].name] += 1
        print("  the worst signal of each set over it: " + ", ".join(f"{k} {v}" for k, v in by_signal.most_common()))
        ratios = sorted(d / t if t > 0 else float("inf") for _, d, t in over)
        print(f"  sets over {lib.TOLERANCE:g}: {len(over)} ({100 * len(over) / len(cases):.1f} %); flavour / twin "
              f"deviation: median {ratios[len(ratios) // 2]:.2g}, max {ratios[-1]:.2g} (rule: <= {TWIN_FACTOR:g})")
        print("  largest: " + "; ".join(f"{n} {d:.2g} (twin {t:.2g})" for n, d, t in sorted(over, key=lambda o: -o[1])[:5]))
        print("  largest over twin: " + "; ".join(f"{n} {d:.2g} (twin {t:.2g})" for n, d, t in
                                                sorted(over, key=lambda o: -o[1] / max(o[2], 1e-300))[:3]))
    print(f"  beyond the rule: {beyond or 'none'}")
    return 1 if mismatches or beyond else 0


if __name__ == "__main__":
    raise SystemExit(main())
