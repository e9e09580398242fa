"""Every per-aircraft fact of the harness, written once.

The two F-4s differ in where JSBSim finds them, how far their tables go in Mach, and how the
flight controllers are tuned for them. Everything else (the identification, the planner, the
runners) is the same code reading these facts. The flight geometry (latitude and heading) is
also here: identification folds the centrifugal relief of Earth's rotation at that latitude into
the model's gravity, and the JSBSim session starts every flight there, so the two must agree.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

# Where `cruise-dash identify` stores each aircraft's tables (aircraft.tables re-exports it): named
# here so that reading an aircraft's measured facts (aircraft.measured, which the planner's imports
# reach through `facts`) loads no table or JSBSim-session code, which is no part of a plan
TABLES_DIR = Path(__file__).resolve().parent / "tables"

# Flights start on the equator heading north (JSBSim's WGS84 Earth). The identified gravity
# removes omega^2 r, the centrifugal relief at this latitude; anywhere else it would be
# omega^2 r cos^2(latitude).
FLIGHT_LATITUDE_DEG = 0.0
FLIGHT_LONGITUDE_DEG = 0.0
FLIGHT_HEADING_DEG = 0.0

# The paper's energy range (docs/design.md §3), used by both aircraft.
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
    """What the harness knows about one aircraft before flying it.

    The two F-4s are written out in full here. Any other JSBSim jet needs no entry: its envelope,
    pitch path and gains are measured by `cruise-dash identify` and read back from its tables'
    provenance (`aircraft.measured`); an entry in OVERRIDES replaces only the fields it sets.
    A field left None is measured.
    """

    name: str
    description: str
    in_package: bool = False      # True: aircraft/<name>/ in this package; False: JSBSim's or a user's folder
    mach_cap: float | None = None  # identification stops here (the data end); None: measured
    altitude_top_m: float | None = None  # the engine tables' top [m]; None: measured
    energy_range_m: tuple[float, float] | None = None   # the plan's energies [m]; None: measured
    pitch_gains: PitchGains | None = None               # None: derived from the measured response
    # how the load-factor loop reaches the elevator: "direct" (the FCS passes fcs/elevator-cmd-norm
    # to the surface as a static map, measured) or "surface" (a fly-by-wire FCS put into its own
    # direct mode by `fcs_settings`); None: measured ("direct" where the map is static, else refused)
    pitch_path: str | None = None
    fcs_settings: tuple[tuple[str, float], ...] = ()    # properties set once in every session
    # the range of fcs/elevator-cmd-norm + fcs/pitch-trim-cmd-norm the surface follows (where the
    # FCS clips it); None: measured (aircraft.pitch_path)
    elevator_limits: tuple[float, float] | None = None
    # the published data its JSBSim files were written from, relative to the project's root (its
    # hash goes into the identification's provenance); None: JSBSim's own files are the source
    data_file: str | None = None


AIRCRAFT: dict[str, AircraftFacts] = {
    "F4PM": AircraftFacts(
        name="F4PM",
        description="F-4 point-mass data of Bryson, Desai & Hoffman (1969) as a JSBSim aircraft",
        in_package=True,
        mach_cap=1.8,             # the published data end at M 1.8; JSBSim's tables clamp beyond
        altitude_top_m=18288.0,   # 60,000 ft: the identification grid's top
        energy_range_m=DEFAULT_ENERGY_RANGE_M,
        pitch_gains=PitchGains(),
        pitch_path="direct",
        elevator_limits=(-1.0, 1.0),   # its FCS clips command + trim at +-1
        data_file="aircraft/F4PM/f4-bryson-1969.json",   # kept beside its XML (a copy of ../shared/data/)
    ),
    "F4N": AircraftFacts(
        name="F4N",
        description="JSBSim's own F-4 (Aeromatic airframe, J79 turbines)",
        mach_cap=2.0,             # the identification grid's end
        altitude_top_m=18288.0,   # 60,000 ft: the grid's top (the J79's tables hold their 50,000 ft column above)
        energy_range_m=DEFAULT_ENERGY_RANGE_M,
        # F4N cruises at 13.5 km (qbar ~8 kPa) and was tuned there
        pitch_gains=PitchGains(ki_n=0.1, path_q_ref_Pa=8000.0),
        pitch_path="direct",
        elevator_limits=(-1.0, 1.0),   # its FCS clips command + trim at +-1
    ),
}
DEFAULT_AIRCRAFT = "F4PM"
# the harness's own aircraft: `--aircraft all`, the regression baselines
AIRCRAFT_NAMES: tuple[str, ...] = tuple(AIRCRAFT)

# Partial entries for JSBSim's own aircraft: only what cannot be measured.
OVERRIDES: dict[str, AircraftFacts] = {
    "f16": AircraftFacts(
        name="f16",
        description="JSBSim's F-16 (fly-by-wire), flown with its FCS's own direct-elevator override",
        # its FCS integrates the stick into a g and pitch-rate command; fcs/fbw-override = 1 is the
        # FCS's own switch that passes stick + trim (clipped to -1..0.44) straight to the elevator
        pitch_path="surface",
        fcs_settings=(("fcs/fbw-override", 1.0),),
    ),
}
PITCH_PATHS = ("direct", "surface")


class UnknownAircraftError(ValueError):
    """An aircraft name that names no aircraft the harness can find."""


def facts(name: str) -> AircraftFacts:
    """The facts of `name`: the registry's entry, else what its identification measured with the
    OVERRIDES entry's fields on top; an unknown name raises UnknownAircraftError (one line)."""
    if name in AIRCRAFT:
        return AIRCRAFT[name]
    from .measured import measured_facts  # reads the stored tables' provenance (and the catalog)

    return measured_facts(name, OVERRIDES.get(name))
