"""`epg export oem LOG.mcap --spacecraft chaser|target [--out F.oem]`: the logged truth as a
CCSDS OEM (KVN, GCRF, UTC) for STK, GMAT, Orekit (tools/analysis/ccsds_oem.py)."""
from __future__ import annotations

from tools.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("export", help="write a run's truth in a standard format (CCSDS OEM)")
    fmt = p.add_subparsers(dest="format", metavar="FORMAT", required=True)
    oem = fmt.add_parser("oem", help="CCSDS Orbit Ephemeris Message (KVN) of one spacecraft's logged truth")
    oem.add_argument("log", help="MCAP file of a run")
    oem.add_argument("--spacecraft", required=True, choices=("chaser", "target"))
    oem.add_argument("--out", help="output file (default: <log folder>/<spacecraft>.oem)")
    oem.set_defaults(func=_run_oem)


def _run_oem(args) -> int:
    import datetime
    import pathlib

    from interfaces.timeutil import iso_to_ns
    from tools.analysis import ccsds_oem
    from tools.cli.runargs import checked_log

    log = checked_log(args.log)
    out = pathlib.Path(args.out) if args.out else log.parent / f"{args.spacecraft}.oem"
    if not out.parent.is_dir():
        raise InputError(f"{out.parent}: no such folder")
    try:
        track = ccsds_oem.truth_track(str(log), args.spacecraft)
        # CREATION_DATE is when this file is made (a header stamp, not simulation logic)
        created = iso_to_ns(datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))
        text = ccsds_oem.oem_text(track, created)
    except (ValueError, ccsds_oem.OemUnavailable) as exc:
        raise InputError(str(exc)) from None
    out.write_text(text, encoding="ascii")
    print(f"epg export oem: {len(track.t_ns)} states of the {args.spacecraft} "
          f"(GCRF, UTC) -> {out}")
    return 0
