"""Flyable profiles: the profile data (segments, laws, predictions), the builders of steady holds
and of track cycles, and the energies a cycle passes through.

May import `ocp/`, `aircraft` and the planner's facts; not `methods/` (the methods build
profiles, not the other way round).
"""
