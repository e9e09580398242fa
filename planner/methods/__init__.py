"""The methods: steady state, the hodograph and its chattering bound, the command altitudes,
the relaxation oscillation (transitions, transients, the realisable cycle), the averaging
oscillation and the exact periodic optimum over theta.

May import `ocp/`, `profiles/`, `aircraft` and the planner's facts; not `plan`, the profile
check or the flyable profiles above it.
"""
