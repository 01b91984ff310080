"""Guard against stale numba caches across modules.

numba's ``cache=True`` keys a function's cache on its own source file only: when a kernel in
another module changes (say ``sim/forces/drag.py``), callers that inlined it
(``composite.derivative``, ``integrator.integrate``) would keep loading the old machine code.
:func:`purge_if_sources_changed` hashes every kernel source of ``sim/environment``,
``sim/forces`` and ``sim/dynamics`` and deletes those packages' numba cache files when the hash
differs from the one recorded at the last purge. Called at import of the composing modules,
before any compiled function runs.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

_PACKAGES = ("environment", "forces", "dynamics")


def purge_if_sources_changed() -> bool:
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha1()
    for pkg in _PACKAGES:
        for src in sorted((root / pkg).glob("*.py")):
            digest.update(src.name.encode())
            digest.update(src.read_bytes())
    stamp = root / "forces" / "__pycache__" / "numba_sources.sha1"
    current = digest.hexdigest()
    try:
        if stamp.exists() and stamp.read_text().strip() == current:
            return False
        for pkg in _PACKAGES:
            for f in list((root / pkg / "__pycache__").glob("*.nb[ic]")):
                f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(current)
    except OSError:
        return False   # read-only install: caches are whatever numba finds
    return True
