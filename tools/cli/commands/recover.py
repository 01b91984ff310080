"""`epg recover LOG.mcap [-o OUT]`: salvage every complete message of a damaged log into a valid MCAP."""
from __future__ import annotations

import pathlib

from tools.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("recover", help="salvage the complete messages of a log cut short (writer killed, file cut)")
    p.add_argument("log", help="damaged MCAP file")
    p.add_argument("-o", "--out", default=None, help="file to write (default LOG.recovered.mcap beside it)")
    p.set_defaults(func=_run)


def default_out(path: pathlib.Path) -> pathlib.Path:
    return path.with_name(path.stem + ".recovered.mcap")


def recover(log: str, out: str | None) -> tuple[pathlib.Path, dict]:
    """Salvage ``log`` into ``out`` (default beside it); prints what was salvaged. InputError on bad paths."""
    from tools.runtime.mcap_io import salvage

    src = pathlib.Path(log)
    if not src.is_file():
        raise InputError(f"{src}: no such file")
    dst = pathlib.Path(out) if out else default_out(src)
    if dst.resolve() == src.resolve():
        raise InputError(f"{dst}: the output must not overwrite the damaged log")
    if not dst.parent.is_dir():
        raise InputError(f"{dst.parent}: no such directory")
    try:
        r = salvage(str(src), str(dst))
    except OSError as exc:
        raise InputError(f"{src}: {exc}") from None
    how = "the whole data section was readable" if r["complete"] else \
        f"read {r['bytes_read']:,} of {r['bytes']:,} bytes, stopped at a damaged record ({r['stopped']})"
    print(f"epg recover: salvaged {r['messages']} messages on {len(r['per_topic'])} channels from {src} -> {dst} "
          f"({how})")
    return dst, r


def _run(args) -> int:
    _, r = recover(args.log, args.out)
    return 0 if r["messages"] else 1
