"""A flight measured: costs over whole cycles, the energy correction, gaps, its status, baselines.

May import `sim_validation.flight`, `planner` and `aircraft`; never JSBSim, never the reports or
the runs above it.
"""
