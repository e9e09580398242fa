"""The planned-against-flown figure: one figure per thread, redrawn for every flight, must give
each flight the PNG a figure of its own gives it (nothing of the flight before leaks in)."""
import threading
from types import SimpleNamespace

import matplotlib.image as mpimg
import numpy as np

import sim_validation.report.flight_figures as ff


def _flight(range_km: float, h_km: float, switches_km: list[float], status: str):
    """A synthetic flight: a climb and a thrust step over `range_km`, with switches there."""
    r = np.linspace(0.0, range_km * 1e3, 400)
    h = h_km * 1e3 + 300.0 * np.sin(r / 7e3)
    hist = {"range_m": r, "altitude_cmd_m": h + 20.0, "altitude_m": h, "energy_m": h + 4e3 + r / 50.0,
            "thrust_fraction_cmd": (r > r[-1] / 2).astype(float), "thrust_fraction": np.clip(r / r[-1], 0, 1)}
    res = SimpleNamespace(history=hist, switches=[SimpleNamespace(range_m=x * 1e3) for x in switches_km],
                          simulator="pointmass", status=status)
    prof = SimpleNamespace(aircraft="F4PM", method="relaxation", theta_N_per_s=0.0)
    return prof, res


def test_a_flights_figure_is_the_same_after_another_flight_as_on_its_own(tmp_path, monkeypatch):
    first = _flight(180.0, 11.0, [0.0, 40.0, 85.0, 130.0, 170.0], "ok")
    second = _flight(60.0, 4.0, [12.0], "off-plan")
    ff.planned_vs_flown(tmp_path / "first.png", *first, None)
    after = ff.planned_vs_flown(tmp_path / "after.png", *second, None)
    monkeypatch.setattr(ff, "_LOCAL", threading.local())   # a process that draws `second` first
    alone = ff.planned_vs_flown(tmp_path / "alone.png", *second, None)
    a, b = mpimg.imread(after), mpimg.imread(alone)
    assert a.shape == b.shape and np.array_equal(a, b)
    assert not np.array_equal(mpimg.imread(tmp_path / "first.png"), a)   # the two flights do differ
    # and what is drawn is the second flight: its range, altitudes and energies inside the panels'
    # limits, hugging them within matplotlib's 5 % margins, and one line per switch in each panel
    fig, (_, res) = ff._LOCAL.figure, second
    h = res.history
    panels = (np.r_[h["altitude_m"], h["altitude_cmd_m"]] / 1e3, h["energy_m"] / 1e3)
    for ax, y in zip(fig.ax[[0, 2]], panels, strict=True):
        for (lo, hi), (d_lo, d_hi) in ((ax.get_xlim(), (0.0, 60.0)), (ax.get_ylim(), (y.min(), y.max()))):
            pad = 0.06 * (d_hi - d_lo)
            assert lo <= d_lo <= lo + pad and hi - pad <= d_hi <= hi
    assert fig.ax[1].get_ylim() == (-0.05, 1.05)
    assert [len(c.get_segments()) for c in fig.switches] == [1, 1, 1]


def test_each_thread_draws_on_a_figure_of_its_own(tmp_path):
    # a Dask worker may run flights on several threads: they must not share one figure
    prof, res = _flight(60.0, 4.0, [12.0], "ok")
    ff.planned_vs_flown(tmp_path / "main.png", prof, res, None)
    seen = []
    t = threading.Thread(target=lambda: (ff.planned_vs_flown(tmp_path / "thread.png", prof, res, None),
                                         seen.append(ff._LOCAL.figure)))
    t.start()
    t.join()
    assert seen and seen[0] is not ff._LOCAL.figure
    assert np.array_equal(mpimg.imread(tmp_path / "main.png"), mpimg.imread(tmp_path / "thread.png"))
