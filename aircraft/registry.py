"""Every per-aircraft fact of the harness, written once.

The two F-4s differ in where JSBSim finds them, how far their tables go in Mach, and how the
flight controllers are tuned for them. Everything else (the identification, the planner, the
runners) is the same code reading these facts. The flight geometry (latitude and heading) is
also here: identification folds the centrifugal relief of Earth's rotation at that latitude into
the model's gravity, and the JSBSim session starts every flight there, so the two must agree.
"""
from __future__ import annotations

from dataclasses import dataclass, field

# Flights start on the equator heading north (JSBSim's WGS84 Earth). The identified gravity
# removes omega^2 r, the centrifugal relief at this latitude; anywhere else it would be
# omega^2 r cos^2(latitude).
FLIGHT_LATITUDE_DEG = 0.0
FLIGHT_LONGITUDE_DEG = 0.0
FLIGHT_HEADING_DEG = 0.0

# The paper's energy range (DESIGN 3), used by both aircraft.
DEFAULT_ENERGY_RANGE_M = (6000.0, 17000.0)


@dataclass(frozen=True)
class PitchGains:
    """Load-factor loop through the elevator, scheduled by q_ref / qbar.

    Chosen by hand on 300 m altitude steps and steady holds (tests/test_flights.py) from the
    static gain elevator -> n: F4PM about 9 g per unit of normalised elevator at qbar 14 kPa
    (-Cm_de / Cm_alpha = 2 rad / rad, elevator 0.35 rad), so Ki_n = 0.2 puts the n loop near
    2 rad/s, above the gamma loop (0.8 rad/s) and below the 20-30 Hz control rate.
    """

    ki_n: float = 0.2             # normalised elevator per g per s
    kp_n: float = 0.02            # normalised elevator per g
    kq: float = 0.3               # normalised elevator per rad/s of pitch rate
    q_ref_Pa: float = 14000.0     # dynamic pressure at which the gains above hold
    path_q_ref_Pa: float = 14000.0  # below this qbar the path loops slow with sqrt(qbar) (JSBSim)
    s_min: float = 0.25           # schedule limits (q_ref / qbar, dimensionless)
    s_max: float = 4.0
    k_phi: float = 1.0            # wings leveller: aileron per rad of bank
    k_p: float = 0.3              # aileron per rad/s of roll rate


@dataclass(frozen=True)
class AircraftFacts:
    """What the harness knows about one aircraft before identifying it."""

    name: str
    description: str
    in_package: bool              # True: aircraft/<name>/ in this package; False: JSBSim's own data root
    mach_cap: float | None        # identification stops here (the data end), None: the tables' own end
    energy_range_m: tuple[float, float] = DEFAULT_ENERGY_RANGE_M
    pitch_gains: PitchGains = field(default_factory=PitchGains)


AIRCRAFT: dict[str, AircraftFacts] = {
    "F4PM": AircraftFacts(
        name="F4PM",
        description="F-4 point-mass data of Bryson, Desai & Hoffman (1969) as a JSBSim aircraft",
        in_package=True,
        mach_cap=1.8,             # the published data end at M 1.8; JSBSim's tables clamp beyond
    ),
    "F4N": AircraftFacts(
        name="F4N",
        description="JSBSim's own F-4 (Aeromatic airframe, J79 turbines)",
        in_package=False,
        mach_cap=None,
        # F4N cruises at 13.5 km (qbar ~8 kPa) and was tuned there
        pitch_gains=PitchGains(ki_n=0.1, path_q_ref_Pa=8000.0),
    ),
}
DEFAULT_AIRCRAFT = "F4PM"
AIRCRAFT_NAMES: tuple[str, ...] = tuple(AIRCRAFT)


class UnknownAircraftError(ValueError):
    """An aircraft name the registry does not hold."""


def facts(name: str) -> AircraftFacts:
    """The registry entry of `name`; an unknown name raises UnknownAircraftError naming the allowed ones."""
    try:
        return AIRCRAFT[name]
    except KeyError:
        raise UnknownAircraftError(f"unknown aircraft {name!r}; allowed: {', '.join(AIRCRAFT_NAMES)}") from None
