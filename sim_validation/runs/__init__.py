"""A run driven: `validate`'s pipeline, the sweeps, the plan cache, the process pool, progress.

Plans each job once (through the plan cache), hands each flight what it needs, flies, measures
and reports. May import `sim_validation.report`, `.measure`, `.flight`, `planner` and
`aircraft`; never the command line.
"""
