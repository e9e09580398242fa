"""A profile flown: guidance, controllers, the envelope, the JSBSim and point-mass runners.

Holds the guidance shared by both simulators, the path and throttle controllers, the JSBSim
loop system and unlagged fuel law, the flight envelope and its failures, the conditioned model
and session (weight, atmosphere, wind), the fast model the loops read, and the flight record
(`flight_record.FlightResult`) both runners return. May import `planner` and `aircraft` (and
JSBSim, through `aircraft.session`); nothing else of `sim_validation`.
"""
