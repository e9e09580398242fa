"""`plan` with the oscillation methods: JSON sections, a given (E1, dE), and profile files."""
import json
import subprocess
import sys

import pytest

from conftest import ROOT
from planner.profile import Profile


def _plan(*args, timeout=240):
    p = subprocess.run([sys.executable, "-m", "sim_validation.cli", "plan", "--aircraft", "F4PM", *args],
                       cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    return p


def test_plan_json_has_relaxation_and_averaging_sections():
    p = _plan("--theta", "0", "--quick", "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    rx, av = doc["relaxation"], doc["averaging"]
    assert set(rx["best"]) >= {"E1_m", "dE_m", "cost_N_per_km"}
    assert set(rx["finite_transient"]) >= {"final_range_m", "cost_N_per_km"}
    assert rx["transients"] and all({"energy_m", "zero_range_cost_N", "fit_residual_N", "converged"} <= set(t)
                                    for t in rx["transients"])
    assert all(t["converged"] for t in rx["transients"])
    # the paper's ordering at theta = 0: chattering < relaxation < steady state
    assert doc["chattering"]["best"]["cost_N_per_km"] < rx["best"]["cost_N_per_km"] \
        < doc["steady_state"]["best"]["cost_N_per_km"]
    assert av["energy_m"] > 0 and av["wavelengths"]
    for w in av["wavelengths"]:
        assert {"wavelength_m", "cost_N_per_km", "hamiltonian_N_per_km", "converged"} <= set(w)
        assert w["cost_N_per_km"] >= av["chattering_cost_N_per_km"] - 1e-9


def test_given_pair_and_profile_files(tmp_path):
    out = tmp_path / "relax.json"
    p = _plan("--theta", "0", "--quick", "--methods", "relaxation", "--E1-km", "11.84", "--dE-km", "3.155",
              "--profile", "relaxation", "--out", str(out), "--json")
    assert p.returncode == 0, p.stderr
    prof = Profile.load(out)
    assert [s.label for s in prof.segments] == ["D", "A", "B", "C"]
    assert prof.notes["E1_m"] == pytest.approx(11840.0) and prof.notes["dE_m"] == pytest.approx(3155.0)
    assert prof.predicted_finite_cost_N_per_m == pytest.approx(prof.cycle_cost_N_per_m(), rel=1e-9)
    out2 = tmp_path / "avg.json"
    p = _plan("--theta", "0", "--quick", "--methods", "averaging", "--profile", "averaging",
              "--wavelength-km", "10", "--out", str(out2))
    assert p.returncode == 0, p.stderr
    prof = Profile.load(out2)
    assert prof.method == "averaging" and prof.segments[0].end.range_m == pytest.approx(10e3)
    assert Profile.from_json(prof.to_json()) == prof


@pytest.mark.parametrize("args", [
    ["--theta", "0", "--E1-km", "11"],                        # without --dE-km
    ["--theta", "0", "--E1-km", "11", "--dE-km", "-1"],
    ["--theta", "0", "--E1-km", "16", "--dE-km", "3"],        # leaves the energy range
    ["--theta", "0", "--methods", "magic"],
    ["--theta", "0", "--profile", "relaxation"],              # no --out
    ["--theta", "0", "--methods", "none", "--profile", "averaging", "--out", "x.json"],
    ["--theta", "0", "--wavelength-km", "0"],
])
def test_bad_method_arguments_exit_2(args, tmp_path):
    p = subprocess.run([sys.executable, "-m", "sim_validation.cli", "plan", *args], cwd=tmp_path,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and p.stdout == ""
    assert list(tmp_path.iterdir()) == []
