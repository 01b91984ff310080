"""Compile the ground's numba kernels before its first contact (the first run of a checkout).

numba compiles a kernel at its first call and caches the machine code next to the source
(``__pycache__/*.nbi``, ``*.nbc``), so only the first run of a checkout pays for it: ~10 s of
CPU for the ground's 24 kernels (``ground.estimation``, ``ground.mean_elements``) on a 2-core
"AMD EPYC" host, ~20 s more for the truth's. Left to the first contact, the ground's compile
comes after the truth's, in series on the run's critical path. :func:`warm` instead runs one
synthetic contact (a deterministic arc of GNSS fixes of a circular 35 deg orbit, no random
numbers, nothing shared with a run) through the same calls, with the same argument types, as
:meth:`ground.component.GroundSegment` makes, so the kernels compile (and are cached) while the
simulator compiles the truth: on a thread of the zenoh ground process, in a child process
beside an in-process run (``python -m ground.warm``). Compiling changes no result: the
kernels are pure functions of their arguments.

:func:`kernels_cached` says whether every kernel already has a cache index (then there is
nothing to gain and nothing is started).
"""
from __future__ import annotations

import os
import sys

import numpy as np

from ground import estimation as _es
from ground import mean_elements as me

#: The synthetic contact: 40 fixes 60 s apart (more than the outlier gate's window of
#: 2 * GATE_HALF_WINDOW + 1, so the gate's kernels compile too) on a near-circular orbit.
_N_FIXES = 40
_DT_S = 60.0
_MEAN = me.MeanElements(6922.5e3, 8e-4, 3e-4, np.radians(35.0), 1.0, 0.3)


def _kernels():
    """The ground's numba dispatchers (those of ``ground.estimation`` and ``ground.mean_elements``)."""
    from numba.core.dispatcher import Dispatcher

    for mod in (_es, me):
        for obj in vars(mod).values():
            if isinstance(obj, Dispatcher):
                yield obj


def kernels_cached() -> bool:
    """True when every ground kernel has a numba cache index (a stale index, after an edit of
    the source, counts as cached: numba then recompiles at the first call, as without this
    module). True also when numba's cache layout is not the one known here (nothing is warmed)."""
    try:
        return all(os.path.exists(d._cache._cache_file._index_path) for d in _kernels()
                   if not d.targetoptions.get("parallel"))  # (the parallel kernel is not used by a run)
    except AttributeError:
        return True


def warm() -> None:
    """Compile the ground's kernels by one synthetic contact's estimate (see the module docstring)."""
    t_s = np.arange(_N_FIXES, dtype=float) * _DT_S
    m = me.propagate_mean(_MEAN, t_s - t_s[-1])
    r, v = me.mean_to_osculating(m)
    ripple = np.sin(np.arange(3 * _N_FIXES, dtype=float)).reshape(_N_FIXES, 3)  # GNSS-like scatter
    r = np.ascontiguousarray(r + 5.0 * ripple)
    v = np.ascontiguousarray(v + 0.05 * ripple)
    _es.estimate_mean_elements(t_s, r, v, epoch_t_s=float(t_s[-1]))
    me.osculating_to_mean(r[:1], v[:1])


def main() -> int:
    warm()
    return 0


if __name__ == "__main__":
    sys.exit(main())
