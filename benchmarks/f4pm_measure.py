"""Measurements behind aircraft/F4PM/README.md (JSBSim through aircraft.session; about 10 s).

    .venv/bin/python benchmarks/f4pm_measure.py

Fuel is always what the tank loses (contents before minus after each step, then refilled), the
F4PM-fuel system's T / Isp drain plus the engines' idle floor; thrust is JSBSim's thrust-lbs.
"""
import math
import sys
from pathlib import Path

import jsbsim
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from aircraft.session import Session  # noqa: E402

DT = 1.0 / 120.0
FT = 0.3048
ISP_S = 1600.0
TANK_LBS = 13000.0


def init(fdm, h_ft, mach, alpha_deg=3.0, lever=0.5, elevator=0.0, gamma_deg=0.0):
    fdm.set_ic(h_ft * FT, mach, alpha_rad=math.radians(alpha_deg), gamma_rad=math.radians(gamma_deg),
               lever=lever, elevator_cmd_norm=elevator)


def tot(fdm, prop):
    return sum(fdm[f"propulsion/engine[{i}]/{prop}"] for i in range(2))


def step(fdm, seconds, lever=None):
    """Run `seconds` [s]; return the fuel [lb] the tank lost (refilled after every step)."""
    lost = 0.0
    for _ in range(int(round(seconds / DT))):
        if lever is not None:
            fdm.set_lever(lever)
        fdm.fdm.run()
        lost += TANK_LBS - fdm["propulsion/tank[0]/contents-lbs"]
        fdm["propulsion/tank[0]/contents-lbs"] = TANK_LBS
    return lost


def idle_vs_cruise(fdm):
    init(fdm, 10000 / FT, 0.85)
    fdm["simulation/do_simple_trim"] = 1
    fdm.freeze()
    step(fdm, 5)  # fuel is not computed in trim: settle
    t, ff = tot(fdm, "thrust-lbs"), step(fdm, 10) / 10
    init(fdm, 10000 / FT, 0.85, lever=0.0)
    fdm.freeze()
    step(fdm, 5)
    ff0 = step(fdm, 10) / 10
    print(f"cruise 10 km M0.85 W {fdm['inertia/weight-lbs']:.0f} (trimmed, frozen): T {t:.1f} lbf, tank loss "
          f"{ff:.5f} lb/s (T/Isp {t / ISP_S:.5f}); lever 0: T {tot(fdm, 'thrust-lbs'):.1f}, tank loss {ff0:.4e} lb/s "
          f"= {100 * ff0 / ff:.4f} % of cruise; engines' own fuel-flow-rate-pps {tot(fdm, 'fuel-flow-rate-pps'):.4e}")


def lever_law(fdm):
    for h_ft, mach in ((0, 0.5), (10000 / FT, 0.85), (12000 / FT, 1.5)):
        rows = []
        for lev in (0, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 1.0):
            init(fdm, h_ft, mach, lever=lev)
            fdm.freeze()
            step(fdm, 5)
            rows.append((lev, tot(fdm, "thrust-lbs"), step(fdm, 1) / 1))
        tmax = rows[-1][1]
        worst = max(abs(t / tmax - lev**2) for lev, t, _ in rows)
        isp = [t / f for _, t, f in rows if t > 0]
        print(f"h {h_ft * FT:.0f} m M {mach}: Tmax {tmax:.0f}; max |T/Tmax - lever^2| {worst:.1e}; "
              f"T/(tank loss) {min(isp):.3f}..{max(isp):.3f} s")


def crossing(ts, x, frac):
    """First time [s] at which x has covered `frac` of its change from x[0] to x[-1]."""
    tgt = x[0] + frac * (x[-1] - x[0])
    return ts[np.where((x - tgt) * np.sign(x[-1] - x[0]) >= 0)[0][0]]


def spool_steps(fdm):
    for h_ft, mach, l0, l1 in ((10000 / FT, 0.85, 0, 1), (10000 / FT, 0.85, 1, 0), (10000 / FT, 0.85, 0.3, 0.7),
                               (10000 / FT, 0.85, 0.5, 0.6), (0, 0.5, 0, 1)):
        init(fdm, h_ft, mach, lever=l0)
        fdm.freeze()
        step(fdm, 10)
        ts, th, ff = [], [], []
        for k in range(120 * 40):
            ff.append(step(fdm, DT, lever=l1) / DT)
            ts.append((k + 1) * DT)
            th.append(tot(fdm, "thrust-lbs"))
        ts, th, ff = map(np.array, (ts, th, ff))
        t50_t, t90_t = crossing(ts, th, 0.5), crossing(ts, th, 0.9)
        t50_f, t90_f = crossing(ts, ff, 0.5), crossing(ts, ff, 0.9)
        print(f"h {h_ft * FT:.0f} m M {mach} lever {l0}->{l1}: thrust t50/t90 {t50_t:.3f}/{t90_t:.3f} s, "
              f"tank-loss t50/t90 {t50_f:.3f}/{t90_f:.3f} s; 40 s tank loss {ff.sum() * DT:.2f} lb vs "
              f"int T/Isp {th.sum() * DT / ISP_S:.2f} lb")


def bang_bang(fdm):
    for h_ft, mach in ((30000.0, 0.85), (10000 / FT, 0.85), (0, 0.6)):
        out = []
        for half in (2, 5, 30):
            init(fdm, h_ft, mach, lever=0)
            fdm.freeze()
            step(fdm, 5)
            lost = thrust_s = 0.0
            for _ in range(max(3, int(60 / half))):
                for lev in (1.0, 0.0):
                    for _ in range(int(half * 120)):
                        lost += step(fdm, DT, lever=lev)
                        thrust_s += tot(fdm, "thrust-lbs") * DT
            ref = thrust_s / ISP_S
            out.append(f"half-period {half} s: {lost:.2f} lb / {ref:.2f} lb = {lost / ref:.6f}")
        print(f"h {h_ft * FT:.0f} m M {mach} lever 0/1 square wave, tank loss / int T/Isp: " + "; ".join(out))


def short_period_sweep(fdm):
    for h in (0, 3000, 6000, 9000, 12000, 15000, 17000):
        line = []
        for mach in (0.4, 0.6, 0.85, 1.0, 1.2, 1.5, 1.8):
            for gamma in (0, -5, -10, -20):
                try:
                    init(fdm, h / FT, mach, gamma_deg=gamma)
                    fdm["simulation/do_simple_trim"] = 1
                    break
                except RuntimeError:
                    gamma = None
            if gamma is None:
                line.append("    --    ")
                continue
            lin = jsbsim.FGLinearization(fdm.fdm)
            a = np.asarray(lin.system_matrix)
            ev = np.linalg.eigvals(a[np.ix_([0, 1, 2, 3], [0, 1, 2, 3])])
            ev = ev[np.argsort(-np.abs(ev))]
            wn = math.sqrt((ev[0] * ev[1]).real)
            zeta = -(ev[0] + ev[1]).real / (2 * wn)
            lat = np.linalg.eigvals(a[np.ix_([4, 5, 6, 8], [4, 5, 6, 8])])
            dr = [e for e in lat if e.imag > 1e-6]
            dz = -dr[0].real / abs(dr[0]) if dr else float("nan")
            line.append(f"{zeta:.2f}/{wn:4.1f}/{dz:.2f}{'*' if gamma else ' '}")
        print(f"h {h:5d} m: " + " ".join(line))


if __name__ == "__main__":
    fdm = Session("F4PM", dt_s=DT)
    idle_vs_cruise(fdm)
    lever_law(fdm)
    spool_steps(fdm)
    bang_bang(fdm)
    print("short period zeta / wn [rad/s] / Dutch-roll zeta; M 0.4 0.6 0.85 1.0 1.2 1.5 1.8; * = trimmed in a descent")
    short_period_sweep(fdm)
