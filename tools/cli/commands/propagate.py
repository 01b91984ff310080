"""`epg propagate CASE.yaml --days N --out states.csv`: run the truth propagator on a case file.

The case file has ``case.epoch_utc``, ``spacecraft`` (``r_gcrf_m``, ``v_gcrf_m_s``, ``mass_kg``,
``drag_area_m2``, ``cd``, ``srp_area_m2``, ``cr``), ``force_model``, ``integrator`` and
``output.step_s`` (see ``scenarios/validation_full.yaml``). Writes CSV
``t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps`` (GCRF) every ``output.step_s``; progress on stderr.
Bad input: one line naming the file and key, exit code 2.
"""
from __future__ import annotations

import math
import sys
import time
from tools.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("propagate", help="propagate a validation case with the truth simulator, write GCRF CSV")
    p.add_argument("case", help="case YAML (e.g. scenarios/validation_full.yaml)")
    p.add_argument("--days", type=float, required=True, help="propagation span (days, at most three years)")
    p.add_argument("--out", required=True, help="output CSV path")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=_run)


#: Rows of output at most (a CSV row is ~100 bytes: 1 GB).
MAX_ROWS = 10_000_000


def load_case(path: str):
    """Parse and check a case file -> (epoch_ns, y0, physical, force_model, integrator, step_s).

    Validation is the scenario loader's (``interfaces.scenario``, case schema): one line
    naming the file and the key, exit code 2. ``force_model`` and ``integrator`` are the
    typed sections (``interfaces.scenario_config``) the propagator takes.
    """
    import numpy as np

    from interfaces import scenario
    from sim.dynamics.propagator import SpacecraftPhysical

    try:
        case = scenario.load(scenario.resolve(path), kind="case")
    except scenario.ScenarioError as exc:
        raise InputError(str(exc)) from None
    cfg = case.config
    sc = cfg.spacecraft
    phys = SpacecraftPhysical(sc.mass_kg, sc.drag_area_m2, sc.cd, sc.srp_area_m2, sc.cr)
    y0 = np.array([*sc.r_gcrf_m, *sc.v_gcrf_m_s, phys.mass_kg])
    return cfg.epoch_ns, y0, phys, cfg.force_model, cfg.integrator, cfg.output.step_s


def check_span(days: float, epoch_ns: int | None = None, step_s: float | None = None) -> None:
    """``--days``: finite, at most MAX_DURATION_DAYS; with the case's epoch and output step
    also inside the time tables and at most MAX_ROWS rows."""
    from interfaces import scenario, scenario_config

    try:
        scenario.check_days(days)
    except scenario.ScenarioError as exc:
        raise InputError(str(exc)) from None
    if epoch_ns is None or step_s is None:
        return
    _, end_ns = scenario_config.time_table_range_ns()
    if epoch_ns + round(days * 86400e9) >= end_ns:
        raise InputError(f"--days: the propagation must end inside the time-scale tables "
                         f"(before {scenario_config.iso_day(end_ns)})")
    rows = days * 86400.0 / step_s
    if rows > MAX_ROWS:
        raise InputError(f"--days: {days:g} days every {step_s:g} s is {rows:,.0f} rows, more than {MAX_ROWS:,}")


def _run(args) -> int:
    from sim.dynamics.propagator import Propagator

    import numpy as np

    check_span(args.days)
    epoch_ns, y0, phys, fm, integ, step = load_case(args.case)
    check_span(args.days, epoch_ns, step)
    prop = Propagator(fm, integ, epoch_ns, phys)
    t_end = args.days * 86400.0
    n_out = int(math.floor(t_end / step + 1e-9)) + 1
    times = np.arange(n_out) * step
    chunk_s = 86400.0 / 4.0
    wall0 = time.perf_counter()
    try:
        out = open(args.out, "w", encoding="ascii", newline="\n")
    except OSError as exc:
        raise InputError(f"--out: cannot write {args.out} ({exc.strerror})") from None
    with out:
        out.write("t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps\n")
        y = y0
        t = 0.0
        written = 0
        while t < t_end:
            t_next = min(t + chunk_s, t_end)
            sel = times[(times > t) | ((times == t) & (written == 0))]
            sel = sel[sel <= t_next]
            y, samples = prop.propagate(t, y, t_next, sample_times_s=sel)
            for ti, s in zip(sel, samples):
                out.write(f"{ti:.3f},{s[0]:.6f},{s[1]:.6f},{s[2]:.6f},{s[3]:.9f},{s[4]:.9f},{s[5]:.9f}\n")
            written += sel.size
            t = t_next
            if not args.quiet:
                print(f"\rpropagate: {t / 86400.0:7.2f} / {args.days:g} days  "
                      f"({time.perf_counter() - wall0:6.1f} s)", end="", file=sys.stderr, flush=True)
    if not args.quiet:
        print(f"\npropagate: {written} states -> {args.out}; {prop.n_fev} force evaluations, "
              f"{prop.n_events} shadow boundaries, {time.perf_counter() - wall0:.2f} s",
              file=sys.stderr)
    return 0
