"""Any JSBSim jet: names and folders, the loaded copy, engines, the FCS's pitch path, the
identification domain and envelope, the pitch gains, against JSBSim itself and the aircraft files."""
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import ROOT

from aircraft import catalog
from aircraft.catalog import UnsupportedAircraftError, resolve
from aircraft.envelope import engine_thrust_range, identification_domain
from aircraft.identification import AERO_ALTITUDE_M, dry_lever_max, thrust_pitch_arm_ft, trimmed_point
from aircraft.pitch_path import ACTUATED, STATIC, measure_path, static_gain_g_per_unit
from aircraft.registry import TABLES_DIR, UnknownAircraftError, facts
from aircraft.session import AircraftFiles, Session, strip_io
from aircraft.tables import load_model
from aircraft.units import FT_TO_M
from sim_validation.cli import main
from sim_validation.flight.unlagged_fuel import UnlaggedFuel

NEW = [n for n in ("737", "f16", "T38", "MD11", "global5000") if (TABLES_DIR / f"{n}.npz").is_file()]


# -- names and folders ------------------------------------------------------------------------
def test_names_resolve_to_jsbsims_folders_and_unknown_ones_say_what_is_allowed():
    assert resolve("737") == "737" and catalog.aircraft_folder("737").parent == catalog.jsbsim_aircraft_root()
    assert resolve("F4PM") == "F4PM" and catalog.aircraft_folder("F4PM").parent == catalog.PACKAGE_AIRCRAFT_DIR
    with pytest.raises(UnknownAircraftError, match=r"'F16' \(did you mean f16\?\).*folder path"):
        resolve("F16")


@pytest.mark.parametrize("name, what", [("c172p", "piston with a propeller"), ("C130", "turbine with a propeller")])
def test_engines_the_harness_cannot_model_are_refused_in_one_line(name, what):
    with pytest.raises(UnsupportedAircraftError, match=what) as e:
        resolve(name)
    assert "\n" not in str(e.value) and "allowed: FGTurbine" in str(e.value)


def test_a_users_folder_is_known_by_its_name_here_and_in_child_processes(tmp_path, monkeypatch):
    monkeypatch.delenv(catalog.USER_DIRS_ENV, raising=False)
    src = catalog.aircraft_folder("T38")
    mine = tmp_path / "MyT38"
    mine.mkdir()
    (mine / "MyT38.xml").write_text((src / "T38.xml").read_text())
    assert resolve(str(mine)) == "MyT38"
    assert catalog.aircraft_folder("MyT38") == mine.resolve()
    s = Session("MyT38")   # the engines come from JSBSim's engine folder, as for T38 itself
    assert s.n_engines == 2 and [p.name for p in s.files.engine_xmls][0] == "J85-GE-5.xml"
    for bad, says in ((tmp_path / "none", "does not exist"), (tmp_path, "holds no"), (ROOT / "aircraft" / "F4PM",
                                                                                      "registered aircraft")):
        with pytest.raises(UnknownAircraftError, match=says):
            resolve(str(bad))


def test_refusals_on_the_command_line_are_one_line_exit_2(capfd):
    assert main(["identify", "--aircraft", "pa28"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pa28: engine" in err[0] and "piston" in err[0]


# -- the loaded copy --------------------------------------------------------------------------
def test_sockets_and_data_logs_leave_the_loaded_copy_and_nothing_else(capfd):
    files = AircraftFiles.find("737")
    text = files.aircraft_xml.read_text()
    stripped = strip_io(text)
    top = [c.tag for c in ET.fromstring(text)]
    assert top.count("input") == 2 and [c.tag for c in ET.fromstring(stripped)] == [t for t in top if t != "input"]
    # every FCS component's <input> stays: the tree below <fdm_config> is the same
    fcs = ET.fromstring(text).find("flight_control")
    assert ET.tostring(fcs) == ET.tostring(ET.fromstring(stripped).find("flight_control"))
    assert strip_io(AircraftFiles.find("F4N").aircraft_xml.read_text()) == AircraftFiles.find(
        "F4N").aircraft_xml.read_text()
    capfd.readouterr()
    Session("737")
    out, err = capfd.readouterr()
    assert "socket" not in (out + err).lower()


# -- engines ----------------------------------------------------------------------------------
@pytest.mark.parametrize("name, want", [("737", 1.0), ("f16", 0.5), ("T38", 0.5), ("F4N", 0.99)])
def test_the_dry_lever_is_where_the_engines_throttle_reaches_its_dry_top(name, want):
    """The F-16's and T-38's FCS double the lever (their afterburners light above throttle 1);
    F4N's J79 lights above 0.99 (FGTurbine augmethod 1)."""
    s = Session(name)
    top = dry_lever_max(s)
    assert top == pytest.approx(want, abs=1e-12)
    dry = UnlaggedFuel(s)     # FGTurbine's dry law, max(thrust x tsfc / (1 - bleed), idle floor)

    def settled(lever):
        s.set_ic(9000.0, 0.8, lever=lever)
        s.freeze()
        s.settle_engines()
        out = s.fuel_flow_pps(), dry.pps()
        s.freeze(False)
        return out

    burnt, law = settled(top)
    assert burnt == pytest.approx(law, rel=1e-6)      # dry at the top of the dry lever
    if top < 1.0:   # just above it the afterburner burns thrust x atsfc: far more than the dry law
        burnt, law = settled(min(top + 0.05, 1.0))
        assert burnt > 1.3 * law


@pytest.mark.parametrize("name, points", [
    ("737", [(9000.0, 0.8, 0.9), (3000.0, 0.5, 0.6), (11000.0, 0.78, 0.3)]),
    ("global5000", [(12000.0, 0.8, 0.95), (2000.0, 0.4, 0.5)]),
])
def test_unlagged_fuel_counts_fgturbine_bleed_against_jsbsims_settled_flow(name, points):
    """The CFM56 (bleed 0.04) and BR710 (0.03) compute their fuel on the thrust before the bleed:
    thrust-lbs x tsfc alone undercounts it by the bleed's share; the law equals JSBSim's settled flow."""
    sess = Session(name)
    unlagged = UnlaggedFuel(sess)
    for h, mach, lever in points:
        sess.set_ic(h, mach, lever=lever)
        sess.freeze()
        sess.settle_engines()
        settled = sess.fuel_flow_pps()
        naive = sum(sess[f"propulsion/engine[{i}]/thrust-lbs"] * sess[f"propulsion/engine[{i}]/tsfc"] / 3600
                    for i in range(sess.n_engines))
        sess.freeze(False)
        assert unlagged.pps() == pytest.approx(settled, rel=1e-9)
        assert naive < settled * (1 - 0.025)


def test_the_lag_status_names_the_aircrafts_engine():
    from sim_validation.measure.status import ENGINE_LAG, flight_status

    row = {"status": "ok", "cycles": 1, "cycles_completed": 1, "cost_sim_N_per_km": 30.0, "aircraft": "737",
           "altitude_err_max_by_law_m": {"hold": 1.0}, "energy_cost_N_per_m": 0.1, "lag_share_pp": 3.0,
           "cycle_energy_error_m": 0.0, "cycle_energy_tolerance_m": 10.0,
           "load_factor_err_rms_g": 0.01}
    status, reason = flight_status(row)
    assert status == ENGINE_LAG and "737's CFM56 x2" in reason and "J79" not in reason


# -- the FCS between the command and the surface ------------------------------------------------
def test_pitch_paths_and_command_limits_against_the_fcs_files():
    """The 737 passes command + trim to its elevator through a summer clipped at +-1 (static); the
    F-16 with its own fcs/fbw-override set clips it at -1 and 0.44 and moves it through a
    kinematic element (actuated); F4PM is static at +-1."""
    p737, pf16, pf4 = (measure_path(Session(n), 0.6, AERO_ALTITUDE_M) for n in ("737", "f16", "F4PM"))
    assert (p737.kind, p737.command_limits) == (STATIC, (-1.0, 1.0))
    assert pf4.kind == STATIC
    assert pf16.kind == ACTUATED and pf16.command_limits[0] == -1.0
    assert pf16.command_limits[1] == pytest.approx(0.44, abs=2e-6)   # f16.xml: elevator-cmd-limiter max 0.44


def test_an_fcs_the_harness_cannot_drive_fails_in_one_line_naming_stage_and_point(capfd, monkeypatch):
    """The F-22's FCS holds its engines' throttle at 0.1 whatever the lever (its own throttle
    logic); with that stage passed, its pitch FCS integrates the command (no override named in the
    registry): each is one line naming the aircraft, the stage and the point, exit 1, no tables."""
    import aircraft.identification as idm

    assert main(["identify", "--aircraft", "f22", "--force", "--json"]) == 1
    out, err = capfd.readouterr()
    lines = err.strip().splitlines()
    assert out == "" and len(lines) == 1
    assert lines[0].startswith("error: f22: identification failed in the throttle map at levers 0, 0.5, 1: ")
    monkeypatch.setattr(idm, "dry_lever_max", lambda s: 1.0)
    assert main(["identify", "--aircraft", "f22", "--force", "--json"]) == 1
    lines = capfd.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: f22: identification failed in the pitch path at M 0.6")
    assert "integrates fcs/elevator-cmd-norm" in lines[0]
    assert not (TABLES_DIR / "f22.npz").exists() and not (TABLES_DIR / "f22.json").exists()


@pytest.mark.parametrize("name, untrimmable", [("f16", 0), ("737", 1)])
def test_the_elevator_trim_is_bracketed_inside_the_fcs_limits(name, untrimmable):
    """Every trim found lies inside the command limits (the F-16's -1..0.44) and zeroes the moment;
    an alpha without one (the 737 above its stall) has the moment of one sign at both limits (JSBSim
    evaluated there apart): never a root outside them, never an exception."""
    from aircraft.identification import aero_point, alphadot_terms

    s = Session(name)
    path = measure_path(Session(name), 0.6, AERO_ALTITUDE_M)
    arm, adot = thrust_pitch_arm_ft(s), alphadot_terms(s)
    lo, hi = path.command_limits

    def moment(alpha, e):
        _, _, m, d = aero_point(s, 0.6, alpha, e, adot, path.settle_in_ic)
        return m + arm * d / math.cos(alpha)

    found, none = 0, 0
    for a_deg in np.arange(-12.0, 30.1, 3.0):
        alpha = math.radians(a_deg)
        r = trimmed_point(s, 0.6, alpha, arm, path)
        if r is None:
            none += 1
            assert moment(alpha, lo) * moment(alpha, hi) > 0, a_deg
        else:
            found += 1
            assert lo <= r[2] <= hi
            assert abs(moment(alpha, r[2])) < 1e-4 * abs(moment(alpha, lo) - moment(alpha, hi))
    assert found >= 5 and none >= untrimmable


# -- the identification domain and the envelope ----------------------------------------------------
def test_the_domain_ends_where_the_engine_and_aero_tables_end():
    """CFM56.xml: MilThrust rows to M 1.2, the last all zeros, so thrust holds to M 1.0; columns to
    60,000 ft, the last all zeros: 50,000 ft. f16.xml: its Cma_M table ends at M 1.2."""
    r = engine_thrust_range(catalog._find_engine_file(catalog.aircraft_folder("737"), "CFM56"))
    assert (r.mach_hi, r.altitude_hi_ft) == (1.0, 50000.0)
    d = identification_domain(AircraftFiles.find("737"), None, None, 2.0, 18288.0)
    assert (d.mach_hi, d.altitude_top_m) == (1.0, pytest.approx(50000 * FT_TO_M))
    d16 = identification_domain(AircraftFiles.find("f16"), None, None, 2.0, 18288.0)
    assert d16.mach_hi == 1.2 and "Cma_M" in d16.why["mach_hi"]
    f4pm = facts("F4PM")
    d4 = identification_domain(AircraftFiles.find("F4PM"), f4pm.mach_cap, f4pm.altitude_top_m, 2.0, 18288.0)
    assert (d4.mach_hi, d4.altitude_top_m) == (1.8, 18288.0)


@pytest.mark.parametrize("name", NEW)
def test_plans_stay_a_stated_margin_below_the_table_top(name):
    model = load_model(name)
    env = model.provenance["envelope"]
    assert model.altitude_range_m[1] == env["plan_altitude_max_m"] <= model.table_altitude_range_m[1] - 500.0 + 1e-9
    lo, hi = facts(name).energy_range_m
    assert lo < env["level_flight_energy_max_m"] * 0.4 and hi < env["level_flight_energy_max_m"]


# -- pitch gains from the static gain ---------------------------------------------------------
def test_the_static_gain_of_f4pm_is_its_hand_worked_one():
    """F4PM (aircraft/F4PM/README.md): Cm_alpha -0.3, Cm_de -0.6 /rad, elevator 0.35 rad per unit,
    no lift from the elevator, AERORP at the CG: one unit of command trims 0.6 x 0.35 / 0.3 = 0.7 rad
    more alpha, so the load factor per unit is 0.7 CL_alpha(M) q S / W."""
    from aircraft.identification import TrimmedSweep, sweep_aero

    model = load_model("F4PM")
    s = Session("F4PM")
    mach = 0.9
    trimmed = TrimmedSweep(np.array([mach]), [], [], [])
    sweep_aero(s, thrust_pitch_arm_ft(s), np.array([mach]), trimmed=trimmed)
    data = json.loads((ROOT / "aircraft" / "F4PM" / "f4-bryson-1969.json").read_text())
    cla = float(np.interp(mach, data["aero"]["mach"], data["aero"]["CLalpha_per_rad"]))
    h = 9000.0
    q = float(model.dynamic_pressure_Pa(h, mach))
    ref = {"mach": mach, "lift_coefficient": 0.3, "dynamic_pressure_Pa": q}
    k = static_gain_g_per_unit(model, trimmed, ref)
    assert k == pytest.approx(0.7 * cla * q * model.wing_area_m2 / model.weight_N, rel=2e-3)


def test_aircraft_list_says_what_is_known(capsys):
    assert main(["aircraft", "list", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["aircraft"]}
    assert rows["F4PM"]["source"] == "registered" and rows["F4PM"]["identified"] == "yes"
    assert "c172p" not in rows and rows["737"]["engines"] == "CFM56 x2"
    for n in NEW:
        assert rows[n]["identified"] == "yes" and rows[n]["envelope"]["ceiling_m"] > 5000
    assert main(["aircraft", "list", "--all", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["aircraft"]}
    assert rows["c172p"]["supported"] is False and "piston" in rows["c172p"]["refusal"]



# -- FGTurbine's idle floor ------------------------------------------------------------------------


def test_an_aircraft_jsbsim_cannot_run_fails_identification_in_one_line(capfd):
    """The stock f104's radar system reads a property nothing defines: JSBSim raises at its first
    IC; identify says so in one line naming the aircraft and the stage, exit 1, nothing written."""
    assert main(["identify", "--aircraft", "f104", "--force"]) == 1
    err = [ln for ln in capfd.readouterr().err.splitlines() if ln.startswith("error:")]
    assert err == ["error: f104: identification failed in loading the aircraft at its first IC (h 9000 m, M 0.6): "
                   "JSBSim cannot run it as its files are: FGPropertyValue::GetValue() The property "
                   "systems/radar/range does not exist"]
    assert not (TABLES_DIR / "f104.npz").exists()
