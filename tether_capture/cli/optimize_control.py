"""``tether-capture optimize-control``: Table 4: commanded-length optimisation for a controlled capture."""
from __future__ import annotations

import sys
from pathlib import Path

from ..core import schema
from ._common import EXIT_OK, EXIT_FAILED, emit, StopOnSignal

NAME = "optimize-control"
HELP = "Table 4: commanded-length optimisation for a controlled capture"


def add_arguments(oc):
    oc.add_argument("case", help="a case file, e.g. config/control/table4_case1.yaml")
    oc.add_argument("--optimizer", choices=schema.OPTIMIZERS, default=None,
                    help="the global search after the SLSQP polish of the nominal profile, or polish alone "
                         "(default: the case file's, dual_annealing)")
    oc.add_argument("--seed", type=int, default=None, help="the optimiser's seed (default: the case file's)")
    oc.add_argument("--max-evaluations", type=int, default=None,
                    help="budget of simulations (default: the case file's max_evaluations)")
    oc.add_argument("--length-cap-km", type=float, default=None, help="cap on the tether length up to release")
    oc.add_argument("--tension-floor-n", type=float, default=None,
                    help="least control tension up to release, the slack threshold (default: the case file's, 2 N)")
    oc.add_argument("--reel-power-cap-w", type=float, default=None,
                    help="cap on T_max x J up to release in W, 0 for none (default: the case file's, 5000 W)")
    oc.add_argument("--replay-segments", type=int, default=0,
                    help="also fly the optimum through the lumped-mass elastic chain with N segments, 1..64 "
                         "(default 0: no replay); a slack segment makes the result invalid (exit 1)")
    oc.add_argument("--out", default=None, help="output directory (default out/control_<case>)")
    oc.add_argument("--no-progress", action="store_true")
    oc.add_argument("--json", action="store_true")
    oc.add_argument("--capture", choices=schema.CAPTURE_RULES_UNPROPAGATED, default=None,
                    help="capture rule (default: the case file's, margin)")
    oc.add_argument("--hill-fraction", type=float, default=None, help="k of --capture stable (default 0.5)")
    oc.add_argument("--gravity", choices=schema.GRAVITY_MODELS, default=None,
                    help="eqs (13)-(15) (the case file's default) or exact point-mass gravity on the reeled "
                         "tether, centre of mass free (core/exact_gravity.py; about 0.3 s a flyby)")


def main(args):
    import yaml

    from .. import data
    from ..analysis import control as C
    from ..core import errors
    from ..outputs import ensure_writable_dir, write_json

    case = C.load_case(args.case)
    # the options that replace a case value of the same name, when given
    changes = {name: getattr(args, name) for name in ("optimizer", "seed", "max_evaluations", "tension_floor_n",
                                                      "reel_power_cap_w", "capture", "hill_fraction", "gravity")
               if getattr(args, name) is not None}
    if args.length_cap_km is not None:
        changes["length_cap_m"] = errors.positive("length_cap_km", args.length_cap_km) * 1e3
    if changes:
        case = C.case_from_dict(dict(case.values, **changes), case.source)
    name = Path(args.case).stem
    out = ensure_writable_dir(Path(args.out) if args.out else Path("out") / f"control_{name}", "out")
    bar = None
    if not args.no_progress:
        from tqdm import tqdm
        bar = tqdm(total=case["max_evaluations"], unit="sim", file=sys.stderr, mininterval=0.5, desc=name)

    def progress(n, total, best):
        if bar is not None and (n - bar.n >= 200 or n == total):
            bar.update(n - bar.n)
            if best is not None:
                bar.set_postfix_str(f"J {best.max_reel_rate:.3f} m/s, e2 {best.e2_at_release:.5f}", refresh=False)

    stop = StopOnSignal()
    try:
        res = C.optimize(case, progress=progress, interrupt=stop)
    finally:
        stop.restore()
        if bar is not None:
            bar.close()
    ev = res.best
    uncontrolled = C.evaluate(case, [1.0] * case["nodes"])
    ps = data.paper_system()
    m_prop = data.arrival(case["planet"]).propellant_mass(ps.payload_mass, ps.specific_impulse, ps.standard_gravity)
    sized = C.sized_mass(case, ev)
    # an interrupted optimisation writes beside, never over, a finished result in the same --out
    tag = name if stop.signum is None else f"{name}_interrupted"
    scen_path = out / f"{tag}_optimized.yaml"
    scen_path.write_text("# written by tether-capture optimize-control: the optimised commanded length\n"
                         + yaml.safe_dump(C.scenario_for(case, ev), sort_keys=False))
    # figures take seconds: an interrupted run leaves its numbers and stops
    figures = C.control_figures(case, ev, out, tag) if stop.signum is None else []
    reel = C.reel_report(case, ev)
    result = ev.as_dict()
    result["reel"] = reel
    replay = C.chain_replay(case, ev, args.replay_segments) if args.replay_segments and ev.ok else None
    result["chain_replay"] = replay
    result.update({"tether_mass_kg": sized["tether_mass_kg"], "diameter_mm": sized["diameter_mm"],
                   "tether_mass_line_density_kg": sized["line_density_mass_kg"], "m_prop_kg": m_prop,
                   "tether_mass_pct_of_propellant": 100.0 * sized["tether_mass_kg"] / m_prop,
                   "evaluations": res.evaluations, "wall_s": res.wall_s, "optimizer": res.method,
                   "uncontrolled_e2_min": uncontrolled.e2_at_release,
                   "paper_max_reel_rate_m_s": C.PAPER_REEL_RATE_M_S.get(name),
                   "length_cap_m": case["length_cap_m"] or None,
                   "within_length_cap": C.within_length_cap(case, ev), "gravity": case["gravity"],
                   "scenario_file": str(scen_path), "figures": figures,
                   "interrupted": stop.signum is not None})
    write_json(out / f"{tag}_result.json", result)
    broken = [what for what, ok in (("BREAKING the length cap", result["within_length_cap"]),
                                    ("BELOW the tension floor", reel["within_tension_floor"]),
                                    ("ABOVE the reel power cap", reel["within_power_cap"])) if not ok]
    # a profile that meets the e2 rule but breaks a constraint is not a capture the case allows
    head = ev.verdict if not ev.captured else ("CAPTURED" if not broken else
                                               "NO CAPTURE within the case's constraints (e2 met)")
    text = (f"{name}: {head}, max |dl/dt| = {ev.max_reel_rate:.3f} m/s "
            f"up to release (paper: {result['paper_max_reel_rate_m_s'] or 'n/a'} m/s)"
            f"{''.join(', ' + b for b in broken)}; "
            f"without control min e2 = {uncontrolled.e2_at_release:.5f}\n"
            f"  release at f = {result['release_true_anomaly_deg']:.2f} deg with e2 = {ev.e2_at_release:.6f}; "
            f"length {ev.length_min / 1e3:.2f} .. {ev.length_max / 1e3:.2f} km; "
            f"control tension {ev.tension_min:.1f} .. {ev.tension_max:.1f} N\n"
            f"  {reel_text(reel)}\n"
            f"{replay_text(replay)}"
            f"  tether sized for this manoeuvre: {sized['tether_mass_kg']:.1f} kg "
            f"({result['tether_mass_pct_of_propellant']:.0f} % of {m_prop:.1f} kg of propellant); "
            f"{res.evaluations} simulations in {res.wall_s:.1f} s\n"
            f"  wrote {scen_path} (tether-capture run it), {', '.join(figures)}")
    if stop.signum is not None:       # the keys every interrupted command's JSON has
        result.update(error=f"tether-capture: optimize-control stopped by signal {stop.signum}; the best so far is "
                      f"written", exit_status=128 + stop.signum)
    emit(args, result, text)
    if stop.signum is not None:
        return 128 + stop.signum
    return EXIT_OK if ev.captured and result["within_length_cap"] and reel["within_power_cap"] \
        and reel["within_tension_floor"] and (replay is None or replay["physically_valid"]) else EXIT_FAILED


def replay_text(r) -> str:
    """The lumped-chain replay's line (empty without one)."""
    if r is None:
        return ""
    return (f"  lumped-chain replay, {r['segments']} segments at {r['young_gpa']:g} GPa: {r['verdict']}; min e2 "
            f"{r['e2_min']:.6f}, segment tension {r['tension_min_n']:.1f} .. {r['tension_max_n']:.1f} N\n")


def reel_text(r: dict) -> str:
    """The reel account's line: slack time, power, energy (and the fixed-mass bound when reeled out)."""
    if "reel_power_peak_w" not in r:
        return "reel account: not simulated to the end"
    cap = "none" if r["reel_power_cap_w"] is None else f"{r['reel_power_cap_w'] / 1e3:g} kW"
    text = (f"reel: {r['time_below_floor_s']:.0f} s below {r['tension_floor_n']:g} N, peak power "
            f"{r['reel_power_peak_w'] / 1e3:.2f} kW (bound T_max J {r['reel_power_bound_w'] / 1e3:.2f} kW, cap {cap}), "
            f"energy {r['reel_energy_j'] / 3.6e6:.3f} kWh ({r['reel_energy_in_j'] / 3.6e6 + 0.0:.3f} kWh reeling in)")
    fm = r.get("fixed_mass")
    if fm:
        text += (f"; with the tether's mass at its longest ({fm['mass_at_longest_kg']:.1f} kg, not "
                 f"{fm['flown_mass_kg']:.1f}): e2 {fm['e2_change']:+.1e}, J {fm['reel_rate_change_m_s']:+.3f} m/s")
    return text
