"""`epg bench [NAME ...]`: run named benchmarks and print their figures."""
from __future__ import annotations

import importlib
import json
import pkgutil
import sys

import tools.bench as _bench
from tools.cli.runargs import count_arg, days_arg
from tools.errors import InputError


def available() -> dict:
    mods = {}
    for info in sorted(pkgutil.iter_modules(_bench.__path__), key=lambda m: m.name):
        mod = importlib.import_module(f"tools.bench.{info.name}")
        if hasattr(mod, "NAME"):  # helpers shared with the tests (satkit_setup) are no benchmarks
            mods[mod.NAME] = mod
    return mods


def register(sub) -> None:
    p = sub.add_parser("bench", help="run named benchmarks and print their figures")
    p.add_argument("names", nargs="*", help="benchmarks to run (default: all); see --list")
    p.add_argument("--list", action="store_true", help="list the benchmarks")
    p.add_argument("--json", action="store_true", help="print figures as JSON")
    p.add_argument("--runs", type=count_arg(1), default=None, help="stress: number of runs (default 5)")
    p.add_argument("--hogs", type=count_arg(0), default=None, help="stress: CPU hog processes (default one per core)")
    p.add_argument("--days", type=days_arg, default=None,
                   help="stress: simulated days per run (default 2); mission: stop after N simulated days (default: all)")
    p.add_argument("--repeat", type=count_arg(1), default=1, help="mission: runs per mode, the fastest kept (default 1)")
    p.add_argument("--safety", action="store_true",
                   help="mission: the runs also do the thrust-loss analysis (epg run --safety), timed on its own")
    p.set_defaults(func=_run)


def _run(args) -> int:
    mods = available()
    if args.list:
        for name, mod in mods.items():
            print(f"{name:12s} {mod.HELP}")
        return 0
    names = args.names or list(mods)
    unknown = [n for n in names if n not in mods]
    if unknown:
        raise InputError(f"unknown benchmark {unknown[0]!r}; known: {', '.join(mods)}")
    results = {}
    for name in names:
        print(f"== bench {name}: {mods[name].HELP}", flush=True)
        try:
            figures = mods[name].run(args)
        except _bench.BenchFailed as exc:
            print(f"epg bench: {name}: {exc}", file=sys.stderr)
            return 1
        results[name] = figures
        if not args.json:
            for key, value in figures.items():
                print(f"  {key:60s} {value}")
    if args.json:
        print(json.dumps(results, indent=2))
    return 0
