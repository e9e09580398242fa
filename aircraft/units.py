"""Unit conversions at the JSBSim edge. Everything inside the project is SI."""

G0_M_PER_S2 = 9.80665          # standard gravity, m/s^2
FT_TO_M = 0.3048
M_TO_FT = 1.0 / FT_TO_M
LBF_TO_N = 4.4482216152605
SLUG_FT3_TO_KG_M3 = 515.378818
RANKINE_TO_K = 5.0 / 9.0
FT2_TO_M2 = FT_TO_M**2
PSF_TO_PA = LBF_TO_N / FT2_TO_M2
# JSBSim reports fuel flow as a mass flow in lbm/s; as a weight flow under standard gravity
# one lbm weighs one lbf, so pps converts to N/s by the same factor as lbf to N.
PPS_TO_N_PER_S = LBF_TO_N
