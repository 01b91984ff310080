"""`epg osc2mean IN.csv OUT.csv`: osculating GCRF states -> Eckstein-Hechler mean elements."""
from __future__ import annotations

import argparse
import csv
import math

import numpy as np
from tools.errors import InputError

IN_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps")
OUT_COLUMNS = ("t_s", "a_m", "e", "i_deg", "raan_deg", "argp_deg", "M_deg", "u_deg", "ex", "ey")


def register(sub) -> None:
    from ground.mean_elements import THEORY_NAME
    p = sub.add_parser(
        "osc2mean", help="convert a CSV of osculating GCRF states to mean elements",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(f"Convert osculating GCRF states to mean orbital elements.\n"
                     f"Theory: {THEORY_NAME},\n"
                     "EGM96 zonals J2..J6 (Eckstein & Hechler 1970, ESRO SR-13); osculating -> mean\n"
                     "by fixed-point iteration to 1e-12 relative.\n"
                     "Input columns:  " + ",".join(IN_COLUMNS) + "\n"
                     "Output columns: " + ",".join(OUT_COLUMNS) + "\n"
                     "(angles in degrees; u = mean argument of latitude; ex, ey = e cos/sin argp)."))
    p.add_argument("input", metavar="IN.csv", help="states, columns " + ",".join(IN_COLUMNS))
    p.add_argument("output", metavar="OUT.csv", help="mean elements, columns " + ",".join(OUT_COLUMNS))
    p.set_defaults(func=_run)


def read_states(path: str):
    """(t_s, r_m, v_m_s) from a states CSV; raises tools.cli.InputError on bad input."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise InputError(f"{path}: empty file")
            header = [h.strip() for h in header]
            missing = [c for c in IN_COLUMNS if c not in header]
            if missing:
                raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
            idx = [header.index(c) for c in IN_COLUMNS]
            rows = []
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not x.strip() for x in row):
                    continue
                try:
                    vals = [float(row[j]) for j in idx]
                except (ValueError, IndexError):
                    raise InputError(f"{path}:{lineno}: not a row of numbers") from None
                if not all(math.isfinite(x) for x in vals):
                    raise InputError(f"{path}:{lineno}: non-finite value")
                rows.append(vals)
    except OSError as exc:
        raise InputError(f"{path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start} of a block)") from None
    except csv.Error as exc:
        raise InputError(f"{path}: not a CSV file ({exc})") from None
    if not rows:
        raise InputError(f"{path}: no states")
    data = np.array(rows)
    return data[:, 0], data[:, 1:4], data[:, 4:7]


def _run(args) -> int:
    from ground import mean_elements as me
    t, r, v = read_states(args.input)
    try:
        with np.errstate(all="ignore"):  # absurd states: judged by the result below, not by warnings
            mean = me.osculating_to_mean(r, v)
    except (ValueError, RuntimeError) as exc:
        raise InputError(f"{args.input}: {exc}") from None
    d = mean.as_dict()
    bad = [k for k, x in d.items() if not np.all(np.isfinite(x))]
    if bad:
        raise InputError(f"{args.input}: no mean elements for these states (non-finite {', '.join(bad)})")
    deg = np.degrees
    cols = [t, d["a_m"], d["e"], deg(d["i_rad"]), deg(d["raan_rad"]), deg(d["argp_rad"]), deg(d["M_rad"]),
            deg(d["u_rad"]), d["ex"], d["ey"]]
    try:
        with open(args.output, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(OUT_COLUMNS)
            for row in zip(*(np.atleast_1d(c) for c in cols)):
                w.writerow([repr(float(x)) for x in row])
    except OSError as exc:
        raise InputError(f"{args.output}: {exc.strerror or exc}") from None
    print(f"epg osc2mean: {len(t)} states -> {args.output} ({me.THEORY_NAME})")
    return 0
