"""Reference values typed in from outside the model: the paper and EN 13001-2.

Nothing else in the report is typed in; every model number is computed.
"""
from __future__ import annotations

# Mijailovic, "General mechanical-mathematical model of truck-crane", Table 1.
# Case I: rope tight, force = weight (model lift case 1); case II: rope not tight, the
# impact load (model lift case 4).
# q7, q8 in rad, q14 in deg.
PAPER_TABLE1 = {
    "q[7]": {"I": {"max": 0.00011, "min": -0.00034, "ampl": 0.00044},
             "II": {"max": 0.00016, "min": -0.00045, "ampl": 0.00061}},
    "q[8]": {"I": {"max": 0.01524, "min": 0.00677, "ampl": 0.00847},
             "II": {"max": 0.02221, "min": 0.00000, "ampl": 0.02221}},
    "q[14]": {"I": {"max": 0.87138, "min": 0.33651, "ampl": 0.53488},
              "II": {"max": 1.06864, "min": 0.01837, "ampl": 1.05028}},
}
# slack/tight ratios as the paper states them (maxima; amplitudes)
PAPER_RATIO_MAX = {"q[7]": 1.49, "q[8]": 1.46, "q[14]": 1.23}
PAPER_RATIO_AMPL = {"q[7]": 1.37, "q[8]": 2.62, "q[14]": 1.96}
# boom length / maximum vertical tip deflection in dynamic conditions
PAPER_L_OVER_DEFLECTION = {"tight lift (case I)": 64.5, "slack lift (case II)": 45.0, "slewing": 66.0}
# paper's Figures 3-4: support S0 separation during case I, S1 minimum
PAPER_Q0_MIN, PAPER_Q1_MIN = 0.0002, 0.0052      # m, as printed next to Fig. 3 and 4 (case I)

# Class value (not the paper's): tilt stiffness of a slewing-ring bearing of a crane of
# this class together with its bolted frames, N m/rad
BEARING_TILT_CLASS = (1e8, 1e9)

# EN 13001-2:2014, dynamic factor phi2 = phi2min + beta2 v_h, drive class HD1
EN13001_BETA2 = {"HC1": 0.17, "HC2": 0.34, "HC3": 0.51, "HC4": 0.68}        # s/m
EN13001_PHI2MIN_HD1 = {"HC1": 1.05, "HC2": 1.10, "HC3": 1.15, "HC4": 1.20}
# Hoisting class from the characteristic vertical displacement delta of the load [m]
# (EN 13001-2, informative annex): the limits below are the rule this report uses,
# not quoted from the standard's clause (validation.md says so).
EN13001_HC_DELTA = (("HC1", 0.8), ("HC2", 0.3), ("HC3", 0.15), ("HC4", 0.0))   # class if delta >= limit
