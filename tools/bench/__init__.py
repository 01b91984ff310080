"""Named benchmarks for `epg bench NAME`.

Each module here defines ``NAME`` (str), ``HELP`` (one line) and ``run(args) -> dict``
returning its figures (printed by the command). Discovery is automatic.
"""
