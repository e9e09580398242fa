"""The planner's named errors: the only exceptions a caller may catch and report as an outcome.

A method that cannot be planned (no feasible cycle, a solver that never converged, an energy
where the hodograph is convex) raises one of these, and the plan records it as that method's
named outcome. Anything else (a TypeError, an IndexError) is a programming error and must fail
the run loudly, so callers catch `PlanningError` and nothing wider.
"""
from __future__ import annotations


class PlanningError(Exception):
    """Base of every planning outcome that is not a result."""


class InfeasibleError(PlanningError, ValueError):
    """The problem asked has no solution in the model's envelope (a fact, not a failure)."""


class SolverError(PlanningError, RuntimeError):
    """A numerical method failed to produce a verified answer (IPOPT, a root finder, a fit)."""
