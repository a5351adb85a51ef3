"""``tether-capture arrival``: Table 2: arrival conditions and chemical propellant (eqs 35-37)."""
from __future__ import annotations

from ._common import EXIT_OK, emit

NAME = "arrival"
HELP = "Table 2: arrival conditions and chemical propellant (eqs 35-37)"


def add_arguments(a):
    a.add_argument("--json", action="store_true")


def main(args):
    from ..data import arrival_table

    rows = arrival_table()
    lines = [f"{'planet':8s} {'mu m^3/s^2':>11s} {'v_inf km/s':>10s} {'r_p km':>9s} {'e':>6s} "
             f"{'dv km/s':>8s} {'m_prop kg':>9s}"]
    for r in rows:
        lines.append(f"{r['planet']:8s} {r['mu_m3_s2']:11.3e} {r['v_inf_km_s']:10.2f} "
                     f"{r['periapsis_radius_km']:9,.0f} {r['e']:6.3f} {r['delta_v_km_s']:8.3f} {r['m_prop_kg']:9.1f}")
    emit(args, {"planets": rows}, "\n".join(lines))
    return EXIT_OK
