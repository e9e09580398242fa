"""Every figure of a plan, in one call: the curves and hodograph, then each method's.

Each figure module is imported only when it draws, so that a caller that never draws (a flight,
`cruise-dash plan` without `--figures`) never imports matplotlib.
"""
from __future__ import annotations

from pathlib import Path

from aircraft.model import AircraftModel
from planner.plan import Plan


def plan_figures(plan: Plan, model: AircraftModel, folder: Path, hodograph_energy_m: float | None = None) -> list[Path]:
    """Every PNG figure of the plan into `folder`: the curves, the hodograph (at
    `hodograph_energy_m`, m; `planner.plots.figures.write_figures`' default if None), then each method's."""
    from .figures import write_figures  # matplotlib only when drawing

    return (write_figures(folder, model, plan.steady, plan.chattering, hodograph_energy_m)
            + method_figures(plan, model, folder))


def method_figures(plan: Plan, model: AircraftModel, folder: Path) -> list[Path]:
    """PNG figures of the oscillation methods into `folder` (after the paper's 2-4 and 6-14, and the
    periodic optimum's: `planner.plots.periodic_figures`)."""
    out: list[Path] = []
    if plan.relaxation is not None and plan.relaxation.feasible:
        from .relaxation_figures import write_relaxation_figures  # matplotlib only when drawing

        out += list(write_relaxation_figures(plan.relaxation, folder, model=model,
                                             command_altitudes=plan.command))
    if plan.averaging is not None:
        from .averaging_figures import averaging_figures

        out += list(averaging_figures(plan.averaging, folder).values())
    if plan.periodic is not None:
        from .periodic_figures import periodic_figures

        out += periodic_figures(plan, model, folder)
    return out
