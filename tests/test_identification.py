"""Stored tables: provenance, atomic writes, and the model's level flight against JSBSim trims."""
import json
import subprocess
import sys

import jsbsim
import numpy as np
import pytest
from conftest import ROOT, stored_aircraft

from aircraft import tables as tables_mod
from aircraft.check import check_model, summarise
from aircraft.identification import sweep_atmosphere
from aircraft.session import AircraftFiles, Session
from aircraft.tables import RawTables, provenance_mismatches


@pytest.mark.parametrize("name", stored_aircraft())
def test_stored_provenance_matches_installed_files(name):
    raw = RawTables.load(name)
    p = raw.provenance
    assert p["jsbsim_version"] == jsbsim.__version__
    assert p["xml_sha256"] == AircraftFiles.find(name).hashes()
    assert p["weight_lbf"] == pytest.approx(41000.0)
    assert provenance_mismatches(p, name) == []
    if name == "F4PM":
        import hashlib

        data = (ROOT / p["data_file"]["path"]).resolve()
        assert p["data_file"]["sha256"] == hashlib.sha256(data.read_bytes()).hexdigest()


def test_provenance_mismatch_is_reported_by_name():
    raw = RawTables.load(stored_aircraft()[0])
    name = raw.provenance["aircraft"]
    bad = json.loads(json.dumps(raw.provenance))
    bad["jsbsim_version"] = "0.0.1"
    key = next(iter(bad["xml_sha256"]))
    bad["xml_sha256"][key] = "0" * 64
    msgs = provenance_mismatches(bad, name)
    assert any("jsbsim 0.0.1" in m for m in msgs)
    assert any(key in m for m in msgs)


def test_engine_file_loaded_is_the_aircrafts_own():
    """F4N's own Engines/ folder wins over the package's engine/ folder (notes/jsbsim.md)."""
    files = AircraftFiles.find("F4N")
    j79 = [p for p in files.engine_xmls if p.name == "J79-GE-11A.xml"][0]
    assert j79.parent.name == "Engines" and j79.parent.parent.name == "F4N"
    assert "0.98" in j79.read_text().split("<tsfc>")[1][:20]


def test_save_is_atomic_and_load_rejects_incomplete(tmp_path):
    raw = RawTables.load(stored_aircraft()[0])
    raw.save("X", folder=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X.json", "X.npz"]
    partial = RawTables({k: v for k, v in raw.arrays.items() if k != "aero_cd"}, raw.provenance)
    with pytest.raises(ValueError, match="aero_cd"):
        partial.save("Y", folder=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X.json", "X.npz"]


def test_atmosphere_sweep_is_jsbsims_standard_atmosphere():
    """Hand-worked ISA values: sea level 288.15 K, 1.225 kg/m^3, 340.29 m/s; 216.65 K above 11 km."""
    atm = sweep_atmosphere(Session("F4N"))
    h = atm["atm_altitude_m"]
    assert atm["atm_temperature_K"][0] == pytest.approx(288.15, abs=0.01)
    assert atm["atm_density_kg_m3"][0] == pytest.approx(1.2250, rel=1e-3)
    assert atm["atm_sound_speed_m_s"][0] == pytest.approx(340.29, rel=1e-4)
    assert np.allclose(atm["atm_temperature_K"][h > 11100], 216.65, atol=0.01)


@pytest.mark.parametrize("name", stored_aircraft())
def test_level_flight_check_against_jsbsim_trims(name):
    """The issue's thresholds: fuel flow median <= 0.5 %, max <= 2 %; drag max <= 1 %."""
    r = summarise(name, check_model(tables_mod.load_model(name), points=25))
    assert r["points"] == 25 and r["trim_failures"] == 0
    assert r["fuel_flow_err_median_pct"] <= 0.5
    assert r["fuel_flow_err_max_pct"] <= 2.0
    assert r["drag_err_max_pct"] <= 1.0
    assert r["lever_err_max"] <= 0.01


@pytest.mark.slow
def test_identify_bad_argument_exits_2_with_one_line():
    r = subprocess.run([sys.executable, "-m", "sim_validation.cli", "identify", "--aircraft", "B52"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "B52" in r.stderr
    assert r.stdout == ""
    r = subprocess.run([sys.executable, "-m", "sim_validation.cli", "identify", "--points", "0"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
