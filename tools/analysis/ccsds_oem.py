"""CCSDS Orbit Ephemeris Message (OEM, CCSDS 502.0-B-3, KVN) of a run's logged truth.

The truth simulator logs each spacecraft's state on ``epg/sim/truth/<spacecraft>``
(:class:`interfaces.messages.TruthStateMsg`: GCRF position and velocity, SI, at the
``truth_log.rate_s`` grid). The OEM carries those states unchanged, in the frame and time
system the standard names: ``REF_FRAME = GCRF``, ``CENTER_NAME = EARTH``,
``TIME_SYSTEM = UTC``, km and km/s, one segment (finite burns keep the states continuous).
STK, GMAT and Orekit read it as it is.

Written and read through the ``ccsds-ndm-py`` library (optional extra ``[ccsds]``): it
builds the message from typed CCSDS structures and validates it before writing, so the
file is not formatted by hand here.

Times: the log's POSIX UTC nanoseconds as ISO-8601 epochs with nine decimals (no leap
second inside a run, see ``interfaces.timeutil``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interfaces import topics
from interfaces.timeutil import NS_PER_S, ns_to_iso

SPACECRAFT = ("chaser", "target")
ORIGINATOR = "EP-Gemini SIL (epg)"


class OemUnavailable(RuntimeError):
    """The optional CCSDS library is not installed."""


@dataclass(frozen=True)
class TruthTrack:
    """One spacecraft's logged truth: ``t_ns`` (n,) UTC ns, ``r_m``/``v_m_s`` (n, 3) GCRF SI."""

    spacecraft: str
    t_ns: np.ndarray
    r_m: np.ndarray
    v_m_s: np.ndarray


def _library():
    try:
        import ccsds_ndm
    except ImportError:
        raise OemUnavailable("CCSDS export needs the ccsds-ndm-py package: pip install -e '.[ccsds]'") from None
    if not hasattr(ccsds_ndm, "Oem"):   # the GPL 'ccsds-ndm' package uses the same import name
        raise OemUnavailable("the installed 'ccsds_ndm' module is not ccsds-ndm-py (pip install ccsds-ndm-py)")
    return ccsds_ndm


def truth_track(log_path: str, spacecraft: str) -> TruthTrack:
    """The logged truth states of ``spacecraft`` in time order (ValueError if there are none)."""
    from tools.runtime.mcap_io import read_messages

    if spacecraft not in SPACECRAFT:
        raise ValueError(f"spacecraft must be one of {', '.join(SPACECRAFT)}, got {spacecraft!r}")
    topic = topics.TRUTH[spacecraft]
    t, r, v = [], [], []
    for _, msg, _ in read_messages(log_path, [topic]):
        t.append(msg.t_ns)
        r.append(msg.r_gcrf_m)
        v.append(msg.v_gcrf_m_s)
    if not t:
        raise ValueError(f"{log_path}: no truth states of the {spacecraft} ({topic})")
    t_ns = np.array(t, dtype=np.int64)
    if np.any(np.diff(t_ns) <= 0):
        raise ValueError(f"{log_path}: truth times of the {spacecraft} are not strictly increasing")
    return TruthTrack(spacecraft, t_ns, np.array(r, dtype=float), np.array(v, dtype=float))


def _epoch(t_ns: int) -> str:
    """OEM epoch: ISO-8601 UTC with nine decimals and no zone letter."""
    s, ns = divmod(int(t_ns), NS_PER_S)
    return ns_to_iso(s * NS_PER_S).rstrip("Z") + f".{ns:09d}"


def oem_text(track: TruthTrack, creation_ns: int, object_id: str | None = None) -> str:
    """The OEM (KVN) of ``track``; ``creation_ns`` (UTC ns) is the header's CREATION_DATE."""
    nd = _library()
    sv = [nd.StateVectorAcc(epoch=_epoch(t), x=r[0] / 1e3, y=r[1] / 1e3, z=r[2] / 1e3,
                            x_dot=v[0] / 1e3, y_dot=v[1] / 1e3, z_dot=v[2] / 1e3)
          for t, r, v in zip(track.t_ns.tolist(), track.r_m.tolist(), track.v_m_s.tolist())]
    step_s = float(np.median(np.diff(track.t_ns))) / NS_PER_S if len(track.t_ns) > 1 else 0.0
    meta = nd.OemMetadata(
        object_name=track.spacecraft.upper(), object_id=object_id or f"EPG-{track.spacecraft.upper()}",
        center_name="EARTH", ref_frame="GCRF", time_system="UTC",
        start_time=_epoch(track.t_ns[0]), stop_time=_epoch(track.t_ns[-1]),
        comment=[f"EP-Gemini SIL truth ({topics.TRUTH[track.spacecraft]}), sampled every {step_s:g} s",
                 "states of the truth propagator, thrust arcs included (continuous, finite burns)"])
    data = nd.OemData(state_vectors=sv)
    oem = nd.Oem(header=nd.OdmHeader(creation_date=_epoch(creation_ns), originator=ORIGINATOR),
                 segments=[nd.OemSegment(metadata=meta, data=data)])
    return oem.to_str("kvn")
