"""The readable table of `cruise-dash plan`: the plan JSON printed for people (N/km and kg/km)."""
from __future__ import annotations


def _num(v, fmt: str) -> str:
    return format(v, fmt) if v is not None else "-"


def format_table(doc: dict, every: int = 5) -> str:
    """The plan JSON (`Plan.to_json`) as text: the best points, every `every`-th energy of the
    curves, the oscillations, notes and timings."""
    out = _header(doc)
    out.append("")
    out.append(f"{'E km':>7} | {'SS N/km':>8} {'kg/km':>7} {'h km':>6} {'M':>5} {'tau':>5} | "
               f"{'CH N/km':>8} {'kg/km':>7} {'hA km':>6} {'hB km':>6} {'share':>5} {'gain%':>6}")
    ss, ch = doc["steady_state"]["curve"], doc["chattering"]["curve"]
    for i in list(range(0, len(ss), every)) + ([len(ss) - 1] if (len(ss) - 1) % every else []):
        out.append(_curve_row(ss[i], ch[i]))
    out += oscillation_lines(doc)
    notes = doc["steady_state"]["notes"] + doc["chattering"]["notes"] + doc["model_warnings"]
    out += [f"note: {n}" for n in notes]
    out.append("time: " + ", ".join(f"{k} {v:.2f} s" for k, v in doc["timing_s"].items()))
    return "\n".join(out)


def _header(doc: dict) -> list[str]:
    out = [f"cruise-dash plan: {doc['aircraft']}, theta = {doc['theta_N_per_s']:.4g} N/s "
           f"({doc['theta_kg_per_s']:.4g} kg/s), W = {doc['weight_N']:.0f} N; costs in N/km (kg/km)"]
    b = doc["steady_state"]["best"]
    if b:
        out.append(f"steady state best: E {b['energy_m'] / 1e3:.3f} km, h {b['altitude_m'] / 1e3:.3f} km, "
                   f"M {b['mach']:.3f}, tau {b['thrust_fraction']:.3f}: {b['cost_N_per_km']:.3f} N/km "
                   f"({b['cost_kg_per_km']:.4f} kg/km)")
    c = doc["chattering"]["best"]
    if c:
        extra = (" (convex: same as steady state)" if c["convex"] else
                 f", A h {c['coast']['altitude_m'] / 1e3:.3f} km M {c['coast']['mach']:.3f} "
                 f"tau {c['coast']['thrust_fraction']:.2f} / B h {c['thrust']['altitude_m'] / 1e3:.3f} km "
                 f"M {c['thrust']['mach']:.3f} tau {c['thrust']['thrust_fraction']:.2f}, share at B "
                 f"{c['thrust_share']:.3f}")
        out.append(f"chattering best:   E {c['energy_m'] / 1e3:.3f} km: {c['cost_N_per_km']:.3f} N/km "
                   f"({c['cost_kg_per_km']:.4f} kg/km){extra}")
    g = doc["chattering"]["max_gain"]
    if g:
        out.append(f"largest chattering gain: {100 * g['gain_fraction']:.2f} % at E {g['energy_m'] / 1e3:.3f} km")
    return out


def _km(v):
    """m -> km, None kept."""
    return v / 1e3 if v is not None else None


def _curve_row(s: dict, q: dict) -> str:
    km = _km
    gain = 100 * q["gain_fraction"] if q["gain_fraction"] is not None else None
    return (f"{s['energy_m'] / 1e3:7.2f} | {_num(s['cost_N_per_km'], '8.3f')} {_num(s['cost_kg_per_km'], '7.4f')} "
            f"{_num(km(s['altitude_m']), '6.2f')} {_num(s['mach'], '5.3f')} {_num(s['thrust_fraction'], '5.3f')} | "
            f"{_num(q['cost_N_per_km'], '8.3f')} {_num(q['cost_kg_per_km'], '7.4f')} "
            f"{_num(km(q['coast_altitude_m']), '6.2f')} {_num(km(q['thrust_altitude_m']), '6.2f')} "
            f"{_num(q['thrust_share'], '5.3f')} {_num(gain, '6.2f')}"
            + (" (no level flight)" if not s["feasible"] else ""))


def oscillation_lines(doc: dict) -> list[str]:
    """The plan table's lines of the oscillation methods of a plan's JSON `doc`."""
    out = []
    rx = doc.get("relaxation")
    if rx:
        b = rx.get("best") or {}
        if rx.get("feasible") and b.get("cost_N_per_km") is not None:
            ft = rx.get("finite_transient") or {}
            out.append("")
            out.append(f"relaxation best: E1 {b['E1_m'] / 1e3:.3f} km, dE {b['dE_m'] / 1e3:.3f} km: "
                       f"{b['cost_N_per_km']:.3f} N/km ({b['cost_kg_per_km']:.4f} kg/km); with "
                       f"{_num(_km(ft.get('final_range_m')), '.0f')} km transients "
                       f"{_num(ft.get('cost_N_per_km'), '.3f')} N/km; solves {rx.get('solve_statuses')}")
            if b.get("degenerate"):     # never flown: say so where the number is read
                out.append(f"  degenerate, not a relaxation cycle (not flown): {'; '.join(b['degenerate_reasons'])}")
        else:
            out.append(f"relaxation: none ({rx.get('error') or '; '.join(rx.get('notes', []))})")
    av = doc.get("averaging")
    if av:
        if av.get("wavelengths"):
            out.append(f"averaging at E {av['energy_m'] / 1e3:.3f} km "
                       f"(c_ch {_num(av.get('chattering_cost_N_per_km'), '.3f')}, "
                       f"c_ss {_num(av.get('steady_cost_N_per_km'), '.3f')} N/km):")
            for w in av["wavelengths"]:
                out.append(f"  wavelength {w['wavelength_m'] / 1e3:7.1f} km: "
                           f"{_num(w.get('cost_N_per_km'), '8.3f')} N/km, "
                           f"H {_num(w.get('hamiltonian_N_per_km'), '8.3f')} N/km, {w.get('status')}")
        else:
            out.append(f"averaging: none ({av.get('error')})")
    per = doc.get("periodic")
    if per:
        out.append(_periodic_line(per))
    return out


def _periodic_line(per: dict) -> str:
    """The periodic answer: the cycle ("optimum" only where every check passed) or the steady state."""
    if per.get("error"):
        return f"periodic: none ({per['error']})"
    c = per.get("best_cycle")
    if per.get("beats_steady"):
        what = "optimum" if c["checks_passed"] else f"best found (checks failed: {', '.join(c['failed_checks'])})"
        return (f"periodic {what}: {c['cost_N_per_km']:.3f} N/km, {100 * per['gain_over_steady']:.3f} % under steady "
                f"state, period {c['period_m'] / 1e3:.1f} km, phases {c['throttle_structure']}, throttle "
                f"{c['throttle_arcs']}")
    return (f"periodic: the steady state, {per['steady_cost_N_per_km']:.3f} N/km (no cycle beats it"
            + (f"; best cycle {c['cost_N_per_km']:.3f} N/km)" if c else ")"))
