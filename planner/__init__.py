"""Energy-state planner: the methods, their transcription, the profiles a plan emits.

Imports `aircraft` only (never JSBSim). Inside, imports run one way, down this list:
- `plots/`: the figures; imported by nothing in the planner;
- `flyable`, `flight_brief`: the flyable profiles of a plan and what each flight is handed;
- `plan`, `profile_check`, `plan_cycles`: a plan's request and schedule, the check of a profile
  against its model, the cycle curves the figures and recordings draw;
- `stages`: the stages a plan runs, each a function of its inputs returning its outcome;
- `methods/`: steady state, hodograph, relaxation, averaging, periodic;
- `profiles/`: the profile data and its builders;
- `ocp/`: the ODE and its collocation;
- `errors`, `theta`, `tolerances`, `paper`, `parallel`: facts and tools any of the above use.
"""
