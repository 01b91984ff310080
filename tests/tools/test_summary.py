"""tools.analysis.summary from hand-made logs: values follow from the messages by construction."""
import math

import pytest

from interfaces.messages import (ClockGrantMsg, FlightTelemetryMsg, PhaseChangeMsg, RelativeStateMsg,
                                 ThrusterEventMsg)
from tools.analysis.summary import summarize_messages

S = 1_000_000_000
DAY = 86400 * S
EP = 1_717_200_000 * S


def tm(t, soc):
    return FlightTelemetryMsg(t, "raan", soc, 0.0, 0.27, 0, 0, 0, 0, 0, 0, 0, True, 0.0)


def burn(bid, t0, dur_s, dv):
    return [("epg/sim/thruster", ThrusterEventMsg(t0, bid, "started", "", 0.0, 0.27, 4.0), t0),
            ("epg/sim/thruster", ThrusterEventMsg(t0 + dur_s * S, bid, "stopped", "", dv, 0.27, 4.0), t0 + dur_s * S)]


def log():
    msgs = [("epg/sim/clock", ClockGrantMsg(EP, 0, EP, EP + 40 * DAY, {}), EP)]
    for t, a, b in ((30, "commissioning", "raan"), (31, "raan", "approach"), (32, "approach", "ellipse_setup"),
                    (33, "ellipse_setup", "circumnavigation")):
        msgs.append(("epg/flight/phase", PhaseChangeMsg(EP + t * DAY, a, b, "x"), EP + t * DAY))
    msgs += burn(1, EP + 30 * DAY + 100 * S, 900, 1.35)
    msgs += burn(2, EP + 30 * DAY + 7000 * S, 300, 0.45)
    msgs += burn(3, EP + 32 * DAY + 100 * S, 600, 0.9)
    msgs += [("epg/flight/telemetry", tm(EP + 30 * DAY, 0.9), EP + 30 * DAY),
             ("epg/flight/telemetry", tm(EP + 31 * DAY, 0.62), EP + 31 * DAY)]
    n = 2 * math.pi / 5736.0
    for k in range(0, 6 * 86400, 600):       # ellipse 7 x 14 x 2.4 km amplitude from day 32.5
        t = EP + 32 * DAY + DAY // 2 + k * S
        x, y, z = -7e3 * math.cos(n * k), 14e3 * math.sin(n * k), 2.4e3 * math.sin(n * k + 0.3)
        msgs.append(("epg/sim/relative", RelativeStateMsg(t, (x, y, z), (0.0, 0.0, 0.0), math.hypot(x, y, z)), t))
    msgs.sort(key=lambda m: m[2])
    return msgs


def test_summary_keys_and_values():
    s = summarize_messages(log(), wall_s=12.5)
    assert s["ellipse_established"]
    assert s["rpo_days"] == pytest.approx(3.0)
    assert s["phase_end_days"] == pytest.approx({"commissioning": 30, "raan": 31, "approach": 32, "ellipse_setup": 33})
    assert s["total_dv_mps"] == pytest.approx(2.7)
    assert s["dv_by_phase_mps"] == pytest.approx({"raan": 1.8, "ellipse_setup": 0.9})
    assert s["max_burn_s"] == 900
    assert s["min_gap_between_burns_s"] == pytest.approx(7000 - 1000)
    assert s["min_soc"] == 0.62
    assert s["wall_s"] == 12.5 and s["messages"] == len(log())
    e = s["ellipse_km"]
    assert e["radial"] == pytest.approx(14.0, rel=0.01)
    assert e["along_track"] == pytest.approx(28.0, rel=0.01)
    assert e["cross_track"] == pytest.approx(4.8, rel=0.01)
    # radial/cross-track distance: sqrt((7 cos)^2 + (2.4 sin(.+0.3))^2) never below ~0.7 km here
    assert 0.0 < s["min_rw_separation_km"] < 2.4


def test_empty_log_has_every_key():
    s = summarize_messages([])
    for k in ("ellipse_established", "rpo_days", "phase_end_days", "total_dv_mps", "dv_by_phase_mps", "ellipse_km",
              "max_burn_s", "min_gap_between_burns_s", "min_soc", "min_rw_separation_km", "wall_s", "messages"):
        assert k in s
    assert not s["ellipse_established"]
