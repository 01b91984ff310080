"""Tests of ground.uplink: payload contents, sequence numbers, key handling."""
import json

import numpy as np
import pytest

from ground import estimation as es
from ground import mean_elements as me
from ground.uplink import UplinkBuilder, build_payload
from interfaces.uplink_frame import HEADER_LEN, MAC_LEN, decode_payload, parse_frame

KEY = bytes(range(32))


def _estimate():
    truth = me.MeanElements(6922.5e3, 0.0008, 0.0003, np.radians(35.008), 1.0, 0.3)
    t = np.arange(60) * 60.0
    r, v = me.mean_to_osculating(me.propagate_mean(truth, t - t[-1]))
    rng = np.random.default_rng(0)
    return es.estimate_mean_elements(t, r + rng.normal(0, 5, r.shape), v + rng.normal(0, 0.05, v.shape))


def test_payload_from_estimates_and_sequence():
    est = _estimate()
    b = UplinkBuilder(KEY, "ground-key-1")
    frames = [b.build(10 ** 18 + k, est, est) for k in range(3)]
    assert [s for s, _ in frames] == [1, 2, 3]
    header, payload, mac, _ = parse_frame(frames[0][1])
    assert header.seq == 1 and header.key_id == "ground-key-1" and header.t_ns == 10 ** 18
    obj = decode_payload(payload)
    assert obj["target"]["epoch_t_s"] == est.epoch_t_s
    assert obj["target"]["sigma"]["u_rad"] == pytest.approx(est.sigma["alpha_rad"])
    assert obj["chaser"]["a_m"] == pytest.approx(est.mean.a_m)
    assert list(json.loads(payload)) == sorted(json.loads(payload))
    assert len(frames[0][1]) == HEADER_LEN + len(payload) + MAC_LEN


def test_builder_rejects_bad_config_and_values():
    with pytest.raises(ValueError):
        UplinkBuilder(b"short", "k")
    with pytest.raises(ValueError):
        UplinkBuilder(KEY, "x" * 17).build(0, _estimate(), _estimate())
    bad = _estimate().to_dict()
    bad["a_m"] = float("nan")
    with pytest.raises(ValueError, match="non-finite"):
        build_payload(bad, bad)
    assert KEY.hex() not in repr(UplinkBuilder(KEY, "k"))
