"""Energy-state planner: the methods, their transcription, the profiles a plan emits.

Imports `aircraft` only (never JSBSim). Its figures are the sub-package `plots/`, which imports
the rest of the planner and is imported by nothing in it.
"""
