"""A run shown: the method tables, the written report, figures of flights and Rerun recordings.

May import `sim_validation.measure`, `sim_validation.flight`, `planner` and `aircraft`; never
JSBSim and never the runs that call it.
"""
