"""The transcription: the point-mass ODE, Hermite-Simpson collocation on phases, the periodic
NLP, the throttle's switching structure and the checks of a cycle.

May import `aircraft` and the planner's facts (`errors`, `tolerances`, `parallel`); nothing
of `methods/` or `profiles/`.
"""
