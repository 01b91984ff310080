"""Compiling the ground's numba kernels ahead of its first contact (ground.warm).

Properties: after ``warm()`` a real contact's estimate (fixes as the ground component builds
them, gating included) compiles no new kernel signature, so the warm-up really covers what the
run calls; on an empty numba cache the kernels are reported cold (and the warm-up is worth
starting), on the checkout's cache after a warm-up they are not.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

CHECK = textwrap.dedent("""
    import json
    import numpy as np
    from ground import estimation as es, mean_elements as me, warm

    def signatures():
        return sum(len(d.signatures) for d in warm._kernels())

    warm.warm()
    after_warm = signatures()
    # One contact as GroundSegment builds it: fromiter arrays, 3 hours of 60-s fixes, 5 m noise.
    rng = np.random.default_rng(7)
    truth = me.MeanElements(6922.5e3, 0.0008, 0.0003, np.radians(35.008), 1.0, 0.3)
    n = 180
    t = np.fromiter((60.0 * k for k in range(n)), float, n)
    m = me.propagate_mean(truth, t - t[-1])
    r, v = me.mean_to_osculating(m)
    r = np.fromiter((x for x in (r + rng.normal(0, 5.0, r.shape)).ravel()), float, 3 * n).reshape(n, 3)
    v = np.fromiter((x for x in (v + rng.normal(0, 0.05, v.shape)).ravel()), float, 3 * n).reshape(n, 3)
    r[17] += 3000.0   # an outlier: the gated re-fit runs too
    est = es.estimate_mean_elements(t, r, v, epoch_t_s=float(t[-1]))
    me.osculating_to_mean(r[None, 0], v[None, 0])
    me.mean_to_osculating(me.propagate_mean(truth, 60.0))
    print(json.dumps({"after_warm": after_warm, "after_contact": signatures(),
                      "rejected": est.n_rejected, "cached": warm.kernels_cached()}))
""")


def _python(code: str, **env) -> dict:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=dict(os.environ, **env), timeout=300)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_contact_after_the_warm_up_compiles_nothing_new():
    got = _python(CHECK)
    assert got["rejected"] >= 1                 # the gate and the re-fit were exercised
    assert got["after_warm"] >= 5             # (kernels called only from kernels come with their callers)
    assert got["after_contact"] == got["after_warm"]
    assert got["cached"]


def test_an_empty_cache_is_cold(tmp_path):
    code = "import json; from ground import warm; print(json.dumps({'cached': warm.kernels_cached()}))"
    assert _python(code, NUMBA_CACHE_DIR=str(tmp_path))["cached"] is False
