"""The paper's slew 0 and support numbering, decided on quantities that are not fitted
(support minima in mm, q7 in rad, lift-off in case II), and the support responses of
both paper cases next to the paper's statements."""
from __future__ import annotations

import math
import time

import numpy as np

from truck_crane.calibration import PAPER_CASE1, case_extremes
from truck_crane.scenarios import PAPER_SLEW, paper_case

from .context import Context, Section, g, md_table
from .references import PAPER_Q0_MIN, PAPER_Q1_MIN, PAPER_TABLE1

# Readings of the paper's slew 0 and support numbering (its text fixes neither; its
# Fig. 1 does): (label, slew.angle_start of the paper's q11 = 0, model support shown as
# the paper's S0, as its S1). The model numbers S0..S3 front left, front right, rear
# left, rear right.
READINGS = (("boom over the rear, S0/S1 front left/right (the model's own slew 0)", 0.0, 0, 1),
            ("slew 0 = boom over the front", math.pi, 0, 1),
            ("slew 0 = boom to the right (over S1, S3)", math.pi / 2, 0, 1),
            ("slew 0 = boom to the left (over S0, S2)", -math.pi / 2, 0, 1),
            ("boom over the rear, S1 = rear left (supports numbered along a side)", 0.0, 0, 2),
            ("boom over the rear, S1 = rear right (supports numbered diagonally)", 0.0, 0, 3),
            ("boom to the right, S0 = rear left (S2)", math.pi / 2, 2, 1),
            ("boom to the left, S0/S1 front right/left (numbering mirrored)", -math.pi / 2, 1, 0))
ADOPTED = 2                    # index in READINGS of the paper scenarios' reading
LEFT, MIRRORED = 3, 7          # the boom to the left, with the model's and the mirrored numbering
# Scales of the absolute errors: the size of the effect each number reads. Supports:
# the paper's q1 min - q0 min (the asymmetry it prints, mm); q7: the paper's amplitude
# of the case (rad).
SUPPORT_SCALE = PAPER_Q1_MIN - PAPER_Q0_MIN
STATEMENT_WEIGHT = 2.0         # the text's statement against one printed number
CASES = ((1, "I"), (2, "II"))


def _run(ctx: Context, case: int, slew: float):
    key = f"paper_case{case}" if slew == PAPER_SLEW else f"paper_case{case}_slew{slew:+.4f}"
    return ctx.run(key, paper_case(case, **{"slew.angle_start": slew}))


def reading_numbers(ctx: Context, slew: float, s0: int, s1: int) -> dict:
    """The non-fitted numbers of one reading: support minima [m], q7 extremes [rad],
    lift-off in case II; and the case I fit quality of the shipped stiffnesses."""
    out = {}
    for c, name in CASES:
        r = _run(ctx, c, slew)
        mins = [float(r[f"q[{i}]"].min()) for i in range(4)]
        out[name] = {"q0_min": mins[s0], "q1_min": mins[s1], "support_min": mins,
                     "q7_max": float(r["q[7]"].max()), "q7_min": float(r["q[7]"].min())}
    m = case_extremes(_run(ctx, 1, slew))
    out["case1_fit"] = max(abs(m[k] / PAPER_CASE1[k] - 1) for k in PAPER_CASE1)
    return out


def errors(e: dict) -> dict:
    """{term: (absolute error in the paper's unit, scaled error, weight)}."""
    p7 = PAPER_TABLE1["q[7]"]
    out = {"q0 min I [mm]": (1e3 * abs(e["I"]["q0_min"] - PAPER_Q0_MIN), abs(e["I"]["q0_min"] - PAPER_Q0_MIN) / SUPPORT_SCALE, 1.0),
           "q1 min I [mm]": (1e3 * abs(e["I"]["q1_min"] - PAPER_Q1_MIN), abs(e["I"]["q1_min"] - PAPER_Q1_MIN) / SUPPORT_SCALE, 1.0)}
    for _, c in CASES:
        for k in ("max", "min"):
            d = abs(e[c][f"q7_{k}"] - p7[c][k])
            out[f"q7 {k} {c} [rad]"] = (d, d / p7[c]["ampl"], 1.0)
    # the text: "minimum differences" between the support responses of cases I and II
    d = max(abs(e["II"][k] - e["I"][k]) for k in ("q0_min", "q1_min"))
    out["S0, S1 min II - I [mm]"] = (1e3 * d, d / SUPPORT_SCALE, STATEMENT_WEIGHT)
    return out


def score(err: dict, families=None, statement_weight=None) -> float:
    """Weighted rms of the scaled errors (``families``: the terms whose name starts so)."""
    terms = [(s, statement_weight if (statement_weight is not None and w != 1.0) else w)
             for k, (_, s, w) in err.items() if families is None or k.startswith(families)]
    return float(np.sqrt(sum(w * s * s for s, w in terms) / sum(w for _, w in terms))) if terms else math.nan


def readings(ctx: Context) -> list[dict]:
    rows = []
    for label, slew, s0, s1 in READINGS:
        e = reading_numbers(ctx, slew, s0, s1)
        e.update(reading=label, slew=slew, s0=s0, s1=s1)
        e["errors"] = errors(e)
        e["lifts_II"] = [i for i, v in enumerate(e["II"]["support_min"]) if v < 0.0]
        e["score"] = score(e["errors"])
        rows.append(e)
    return rows


def winners(rows: list[dict]) -> dict:
    """The best reading under each weighting: the decision's robustness."""
    ways = {"all terms, statement weight 2 (the score)": {},
            "all terms, statement weight 1": {"statement_weight": 1.0},
            "all terms, statement weight 0": {"statement_weight": 0.0},
            "all terms, statement weight 4": {"statement_weight": 4.0},
            "support minima only": {"families": ("q0", "q1")},
            "q7 only": {"families": ("q7",)},
            "statement only": {"families": ("S0",)}}
    out = {}
    for way, kw in ways.items():
        s = [score(e["errors"], **kw) for e in rows]
        best = int(np.nanargmin(s))
        ties = [i for i, v in enumerate(s) if v <= s[best] * 1.05]
        out[way] = {"best": best, "within_5_percent": ties, "scores": s}
    return out


def decide(rows: list[dict], best: int, tie: float = 1.05) -> int:
    """The reading decided: the slew of the best score; at that slew the model's own
    numbering (S0/S1 front left/right) unless another numbering scores better by more
    than the tie margin (readings of one slew are the same runs, only labelled apart)."""
    slew = rows[best]["slew"]
    own = [i for i, e in enumerate(rows) if e["slew"] == slew and (e["s0"], e["s1"]) == (0, 1)]
    if own and rows[own[0]]["score"] <= tie * rows[best]["score"]:
        return own[0]
    return best


def _mm(x):
    return g(1e3 * x, 3)


def support_table(ctx: Context, slews) -> list[list]:
    rows = []
    for label, slew in slews:
        for c, name in CASES:
            r = _run(ctx, c, slew)
            cells = []
            for i in range(4):
                q = 1e3 * r[f"q[{i}]"]
                cells.append(f"{g(float(q.min()), 3)} / {g(float(q.max()), 3)}")
            lifted = [f"S{i}" for i in range(4) if r[f"q[{i}]"].min() < 0.0]
            rows.append([label, name, *cells, ", ".join(lifted) or "none"])
    return rows


def section_orientation(ctx: Context) -> Section:
    t0 = time.perf_counter()
    rows = readings(ctx)
    win = winners(rows)
    best = win["all terms, statement weight 2 (the score)"]["best"]
    chosen = decide(rows, best)
    adopted = rows[ADOPTED]
    assert adopted["slew"] == PAPER_SLEW, "READINGS[ADOPTED] is not the paper scenarios' slew"
    terms = list(rows[0]["errors"])
    table = []
    for i, e in enumerate(rows):
        a, b = e["I"], e["II"]
        table.append([i + 1, e["reading"], _mm(a["q0_min"]), _mm(a["q1_min"]), g(a["q7_max"], 3), g(a["q7_min"], 3),
                      g(b["q7_max"], 3), g(b["q7_min"], 3), _mm(b["q0_min"]), _mm(b["q1_min"]),
                      ", ".join(f"S{k} {_mm(b['support_min'][k])} mm" for k in e["lifts_II"]) or "none",
                      f"{100 * e['case1_fit']:.1f} %"])
    etable = [[i + 1] + [g(e["errors"][t][0], 2) for t in terms] + [f"{e['score']:.3f}"] for i, e in enumerate(rows)]
    p7 = PAPER_TABLE1["q[7]"]
    wrows = [[way, f"{w['best'] + 1}", ", ".join(str(k + 1) for k in w["within_5_percent"])] for way, w in win.items()]
    rear = rows[0]
    fit_lo, fit_hi = (100 * f(e["case1_fit"] for e in rows) for f in (min, max))
    supports = support_table(ctx, (("adopted: boom to the right", PAPER_SLEW), ("the model's slew 0: boom over the rear", 0.0)))
    decided = chosen == ADOPTED
    numbers = {"readings": [{k: v for k, v in e.items()} for e in rows], "winners": win, "best": best,
               "decided": chosen, "adopted": ADOPTED, "paper_slew": PAPER_SLEW}
    if best == chosen:
        why = f'Reading {best + 1} ("{rows[best]["reading"]}") has the best score.'
    else:
        why = (f'The best score is reading {best + 1} ("{rows[best]["reading"]}"), {rows[best]["score"]:.3f}; '
               f'reading {chosen + 1} ("{rows[chosen]["reading"]}") is the same runs with the model\'s own support '
               f'numbering and scores {rows[chosen]["score"]:.3f}, within 5 %, so the slew is decided and the '
               f'numbering kept.')
    if decided:
        why += f" Reading {chosen + 1} is adopted for the paper scenarios"
    else:
        why += (f" The paper scenarios use reading {ADOPTED + 1}, which this table no longer selects"
                f" (change `truck_crane.scenarios.PAPER_SLEW`)")
    md = f"""The paper's text fixes neither the direction of its slew 0 nor the numbering of its
supports S0..S3 (both are in its Fig. 1). Section 1 runs the paper's cases at the
reading decided here. The decision uses only numbers that the calibration does not fit:

- the support minima the paper prints for case I: q0 min {PAPER_Q0_MIN * 1e3:g} mm ("a minor
  separation" at S0) and q1 min {PAPER_Q1_MIN * 1e3:g} mm;
- q7 in both cases (Table 1): {p7['I']['max']} / {p7['I']['min']} rad (I), {p7['II']['max']} /
  {p7['II']['min']} rad (II);
- the text's statement that the support responses of cases I and II show "minimum
  differences": the paper's S0 and S1 minima change little from case I to II, and no
  pad lifts off in case II.

Each number is judged by its absolute error in the unit the paper prints, scaled by the
size of the effect it reads (supports: the paper's q1 min - q0 min =
{SUPPORT_SCALE * 1e3:g} mm; q7: the paper's amplitude of the case,
{p7['I']['ampl']} and {p7['II']['ampl']} rad). The statement enters as the largest change
of the paper's S0 or S1 minimum from case I to case II, on the same support scale, with
weight {STATEMENT_WEIGHT:g} against 1 for each printed number. Score = weighted rms of
the scaled errors. Every reading is run with the shipped stiffnesses, fitted at the
adopted reading; the fitted numbers do not decide (last column: the largest case I
error of q8 and q14 max and min, {fit_lo:.1f}-{fit_hi:.1f} % over the readings, within the
calibration's 10 % for every one).

Each reading's numbers (paper case I unless marked II):

{md_table(["#", "reading", "q0 min [mm]", "q1 min [mm]", "q7 max [rad]", "q7 min [rad]", "II: q7 max [rad]", "II: q7 min [rad]", "II: q0 min [mm]", "II: q1 min [mm]", "II: pads lifted", "case I fit error"], table)}

Paper: q0 min {PAPER_Q0_MIN * 1e3:g} mm, q1 min {PAPER_Q1_MIN * 1e3:g} mm; q7 {p7['I']['max']} / {p7['I']['min']} rad
(I), {p7['II']['max']} / {p7['II']['min']} rad (II); case II: "minimum differences", no pad lifted.

Absolute errors (mm for supports, rad for q7) and the score:

{md_table(["#"] + terms + ["score"], etable)}

Best reading under each weighting (and the readings within 5 % of its score):

{md_table(["weighting", "best", "within 5 %"], wrows)}

**Decision.** {why}
(`truck_crane.scenarios.PAPER_SLEW` = {math.degrees(PAPER_SLEW):g} deg: the paper's q11 = 0 is the
model's slew 90 deg; the model's own frame, slew 0 with the boom over the rear, and its
support numbering stay as `model.md` defines them). With the boom over the right side
the unloaded side's S0 stays {_mm(adopted['I']['q0_min'])} mm pressed (paper {PAPER_Q0_MIN * 1e3:g} mm) and the
loaded S1 {_mm(adopted['I']['q1_min'])} mm (paper {PAPER_Q1_MIN * 1e3:g} mm); q7 swings through
{g(adopted['I']['q7_max'], 2)} / {g(adopted['I']['q7_min'], 2)} rad (paper {p7['I']['max']} / {p7['I']['min']}), against
{g(rear['I']['q7_max'], 2)} / {g(rear['I']['q7_min'], 2)} rad with the boom over the rear; in case II no pad
lifts off ({"" if not adopted['lifts_II'] else "lifted: " + ", ".join(f"S{k}" for k in adopted['lifts_II']) + "; "}the boom over the rear lifts
{", ".join(f"S{k} by {_mm(-rear['II']['support_min'][k])} mm" for k in rear['lifts_II']) or "none"}). The two side readings
are near mirror images: the supports tell them apart only through the numbering (with
the model's S0/S1 front left/right, the boom to the left gives q0 and q1 the other way
round, reading {LEFT + 1}; mirrored numbering, reading {MIRRORED + 1}, makes it the right's twin), and q7
only through the upper structure's lateral offsets and q7's sign, both estimates or
conventions of the model. Of the two, the right needs no change to the model's support
numbering. The fitted quantities barely depend on the reading (case I errors of the
shipped fit in the last column of the first table); the shipped stiffnesses are
fitted on the adopted reading (`python -m truck_crane.calibration`), and this table,
run with them, {"selects it" if decided else "does not select it"}. What the adopted reading leaves:
the unloaded side's pads stay about a millimetre pressed where the paper's S0 nearly
separates ({_mm(adopted['I']['q0_min'])} and {_mm(adopted['I']['support_min'][2])} mm against {PAPER_Q0_MIN * 1e3:g} mm), a number set by the
carrier's weight and its distribution over the pads, which are estimates; q7 is taken
apart in the next section.

Support responses of both paper cases (compression q0..q3 in mm, min / max; < 0 lifted):

{md_table(["reading", "case", "S0 (front left)", "S1 (front right)", "S2 (rear left)", "S3 (rear right)", "pads lifted"], supports)}

Paper: case I q0 min {PAPER_Q0_MIN * 1e3:g} mm ("a minor separation"), q1 min {PAPER_Q1_MIN * 1e3:g} mm; case II
"minimum differences" from case I.
"""
    return Section("orientation", "The paper's slew 0 and support numbering", md, numbers, time.perf_counter() - t0)
