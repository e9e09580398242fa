"""A profile's planned cycle energies (planner.profiles.cycle_energies), hand-worked on small profiles."""
import numpy as np
import pytest

from aircraft.units import G0_M_PER_S2
from planner.profiles.cycle_energies import planned_energies
from planner.profiles.profile import EndCondition, Prediction, Profile, Segment
from planner.tolerances import MIN_DELTA_E_M, switch_energy_tolerance_m


class _Atmosphere:
    """Sound speed 300 m/s everywhere: E = h + (300 M)^2 / (2 g0) by hand."""

    def sound_speed_m_s(self, h):
        return 300.0 + 0.0 * np.asarray(h, float)


def _e(h, v):
    return h + v * v / (2.0 * G0_M_PER_S2)


def _profile(segments, h0=9000.0, m0=0.8, **notes):
    return Profile(aircraft="X", method="relaxation", theta_N_per_s=0.0, weight_N=1.8e5, initial_altitude_m=h0,
                   initial_mach=m0, segments=segments, notes=notes)


P = Prediction(1.0, 1.0, 1.0)


def test_a_hold_spans_nothing():
    hold = Segment("steady", "hold", EndCondition("range", range_m=1e4), P, altitude_m=9000.0, mach=0.8)
    pe = planned_energies(_profile([hold]), _Atmosphere())
    assert pe.span_m == 0.0 and [s.energy_m for s in pe.switches] == [pytest.approx(_e(9000.0, 240.0))]
    assert switch_energy_tolerance_m(pe.span_m) == 100.0


def test_a_relaxation_cycle_spans_its_two_energies():
    e1, e2 = 11842.0, 14997.0
    d = Segment("D", "command", EndCondition("energy", energy_m=e2, direction=1), P, thrust_fraction=1.0,
                energy_table_m=[e1, e2], altitude_table_m=[8000.0, 9000.0])
    a = Segment("A", "track", EndCondition("range", range_m=2e4), P, range_table_m=[0.0, 2e4],
                altitude_track_m=[9000.0, 11000.0], gamma_track_rad=[0.0, 0.0], thrust_fraction_track=[1.0, 0.0],
                energy_m=e2)
    b = Segment("B", "command", EndCondition("energy", energy_m=e1, direction=-1), P, thrust_fraction=0.0,
                energy_table_m=[e1, e2], altitude_table_m=[10000.0, 11000.0])
    c = Segment("C", "track", EndCondition("range", range_m=2e4), P, range_table_m=[0.0, 2e4],
                altitude_track_m=[10000.0, 8000.0], gamma_track_rad=[0.0, 0.0], thrust_fraction_track=[0.0, 1.0],
                energy_m=e1)
    h0 = 8000.0
    m0 = float(np.sqrt(2 * G0_M_PER_S2 * (e1 - h0)) / 300.0)
    pe = planned_energies(_profile([d, a, b, c], h0=h0, m0=m0), _Atmosphere())
    assert pe.low_m == pytest.approx(e1) and pe.high_m == pytest.approx(e2)
    assert [s.energy_m for s in pe.switches] == pytest.approx([e1, e2, e2, e1])
    assert switch_energy_tolerance_m(pe.span_m) == pytest.approx(0.05 * (e2 - e1))
    assert MIN_DELTA_E_M == 2 * switch_energy_tolerance_m(0.0)


def test_a_track_with_speeds_spans_its_energies_and_names_its_throttle_switches():
    r = [0.0, 1e4, 2e4, 3e4, 4e4]
    h = [9000.0, 9500.0, 10000.0, 9500.0, 9000.0]
    v = [260.0, 250.0, 230.0, 240.0, 260.0]
    tau = [1.0, 1.0, 0.0, 0.0, 1.0]
    seg = Segment("period", "track", EndCondition("range", range_m=4e4), P, range_table_m=r, altitude_track_m=h,
                  gamma_track_rad=[0.0] * 5, thrust_fraction_track=tau, speed_track_m_s=v)
    pe = planned_energies(_profile([seg]), _Atmosphere())
    e = [_e(hh, vv) for hh, vv in zip(h, v, strict=True)]
    assert pe.low_m == pytest.approx(min(e)) and pe.high_m == pytest.approx(max(e))
    inside = [s for s in pe.switches if s.offset_m is not None]
    assert [s.offset_m for s in inside] == [1.5e4, 3.5e4]
    assert [s.energy_m for s in inside] == pytest.approx([0.5 * (e[1] + e[2]), 0.5 * (e[3] + e[4])])
