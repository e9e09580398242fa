"""The simulators a profile is flown in, by name (no imports: the command line's argument checks
read them without loading the pipeline, its recordings or Dask)."""

SIMULATORS = ("jsbsim", "pointmass")   # JSBSim's 6-DOF F-4, the planner's own point mass
