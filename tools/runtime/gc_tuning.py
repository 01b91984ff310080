"""The cyclic garbage collector's settings while a run's loop goes (throughput, not latency).

A run makes and drops ~500,000 messages, each with its tuples, in every process that handles
them; almost all are freed by reference counting the moment they are recorded or consumed. With
CPython's default young-generation threshold (700 net allocations) the collector still runs
~380 times in 20 simulated days, and its older-generation passes walk every live object of the
process, the ~100,000 of numpy, scipy and numba's modules included: 0.26 s of a 4.6 s
single-threaded in-process run (5 %), with the GIL held, so the truth's worker thread waits too.

:func:`run_gc` moves every object alive at its start (the imports, the built components) to
the collector's permanent generation (``gc.freeze``), so no pass walks them again, and raises
the young threshold to :data:`RUN_GEN0_THRESHOLD`: the same 20 days then collect 3 times, in
0.06 s. Reference cycles are still collected, later; nothing the run computes depends on
when (no component has a finaliser). On exit the thresholds are restored and the frozen objects
unfrozen, so a process that runs many missions (a campaign worker) can still free one run's
cycles after it.
"""
from __future__ import annotations

import contextlib
import gc
from typing import Iterator

#: Young-generation threshold while a run goes (net allocations of tracked objects between
#: collections; CPython's default is 700): ~5 MB of young objects at most between passes.
RUN_GEN0_THRESHOLD = 50_000


def tune_for_run(gen0_threshold: int = RUN_GEN0_THRESHOLD) -> tuple[int, int, int]:
    """From now on: objects alive now frozen, the young threshold raised (a process that runs
    one mission: the zenoh processes). Returns the thresholds it replaced."""
    before = gc.get_threshold()
    gc.freeze()
    gc.set_threshold(gen0_threshold, *before[1:])
    return before


@contextlib.contextmanager
def run_gc(gen0_threshold: int = RUN_GEN0_THRESHOLD) -> Iterator[None]:
    """:func:`tune_for_run` within the block, undone on exit (the in-process run)."""
    before = tune_for_run(gen0_threshold)
    try:
        yield
    finally:
        gc.set_threshold(*before)
        gc.unfreeze()
