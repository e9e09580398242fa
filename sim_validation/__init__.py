"""The harness around the planner: flights, their measurement, reports and recordings, runs, CLI.

Five sub-packages, each importing only those listed before it (and `planner`, `aircraft`):

- `flight/`: a profile flown in JSBSim or on the point mass, and the flight record both return;
- `measure/`: a flight's costs, gaps and status, and the regression baselines;
- `report/`: tables, figures, Rerun recordings and the written report of a run;
- `runs/`: `validate` and the sweeps: planning through the plan cache, the process pool, progress;
- `cli/`: the `cruise-dash` command line (parse, check, call, print).

JSBSim flies only in `flight/`, through `aircraft.session`. The layout is drawn in docs/design.md §2.1.
"""
