"""The planner's figures (PNG): the curves and hodograph, and each method's after the paper's.

Figures draw; they compute nothing a number depends on (what they show is computed in the
planner's modules, e.g. `planner.plan_cycles`). `canvas` is the one place matplotlib's backend
is chosen and a figure is written. May import the rest of `planner` and `aircraft`; nothing
else of `planner` imports it.
"""
