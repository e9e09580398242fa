"""Energy-state planner: steady state, hodograph and chattering, command altitudes."""
