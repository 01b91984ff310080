"""The post-run summary books the delta-v the truth delivered (``TruthFiringMsg``), never the
thruster's report: with a lost thruster that reports the commanded delta-v, the summary's total is
the rocket equation on the chaser's true mass drop; on a nominal run the truth record and the
thruster's report agree firing by firing (and an older log's
fallback, the thruster's events, gives the same firings).

Short scenario, in-process; thruster_loss moved to day 0.5 (as in test_fault_profiles.py).
"""
import dataclasses
import json
import math

import pytest
import yaml

from interfaces.astro.constants import G0_M_S2
from interfaces.scenario import default_path, load
from tools.analysis import logdata
from tools.analysis.summary import compute_summary
from tools.cli.runargs import with_fault_profile
from tools.runtime.inprocess import run_in_process
from tools.runtime.mcap_io import read_messages

SCEN = default_path().parent
DAY_NS = 86400 * 10**9


def _fly(tmp, days: float, profile=None):
    sc = load(SCEN / "short_setup.yaml")
    if profile is not None:
        sc = with_fault_profile(sc, str(profile))
    sc = sc.with_overrides(days=days)
    run_in_process(sc, tmp / "run")
    log: dict = {}
    for topic, msg, _ in read_messages(str(tmp / "run" / "log.mcap")):
        log.setdefault(topic, []).append(msg)
    return sc, log, compute_summary(str(tmp / "run" / "log.mcap"))


def _rocket_dv(sc, log) -> float:
    """Isp g0 ln(m0 / m_end) from the logged truth mass of the chaser (only thrust changes it)."""
    m = [t.mass_kg for t in log["epg/sim/truth/chaser"]]
    return sc.config.chaser.thruster.isp_s * G0_M_S2 * math.log(m[0] / m[-1])


def _one_record_per_stop(log):
    recs = log.get("epg/sim/firing", [])
    stopped = [m for m in log["epg/sim/thruster"] if m.kind == "stopped"]
    assert [(r.burn_id, r.t_ns) for r in recs] == [(m.burn_id, m.t_ns) for m in stopped]
    assert len({r.burn_id for r in recs}) == len(recs)
    return recs, stopped


@pytest.fixture(scope="module")
def loss(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("loss")
    raw = yaml.safe_load((SCEN / "faults" / "thruster_loss.yaml").read_text())
    (f,) = raw["faults"]
    assert f["reports"] == "commanded"
    f["start_days"] = 0.5
    prof = tmp / "thruster_loss.yaml"
    prof.write_text(yaml.safe_dump(raw))
    return _fly(tmp, 3.0, prof)


def test_a_lost_thruster_reporting_the_commanded_dv_does_not_fool_the_summary(loss):
    sc, log, s = loss
    recs, stopped = _one_record_per_stop(log)
    lost = sc.epoch_ns + DAY_NS // 2
    after = [r for r in recs if r.start_ns >= lost]
    reported = {m.burn_id: m.dv_m_s for m in stopped}
    assert after and all(r.dv_m_s == 0.0 and r.thrust_n == 0.0 and r.mass_kg == r.mass_start_kg for r in after)
    assert all(reported[r.burn_id] > 0.0 for r in after)                # the thruster says it fired
    truth_dv = _rocket_dv(sc, log)
    assert s["total_dv_mps"] == pytest.approx(truth_dv, rel=1e-9)
    assert sum(reported.values()) > truth_dv + 0.5 * sum(reported[r.burn_id] for r in after)
    assert s["rpo_dv_mps"] + s["keeping_dv_mps"] == pytest.approx(truth_dv, rel=1e-9)


def test_a_nominal_run_truth_record_equals_the_thruster_report(tmp_path):
    sc, log, s = _fly(tmp_path, 1.5)
    recs, stopped = _one_record_per_stop(log)
    assert len(recs) >= 2
    cmds = {c.burn_id: c for c in log["epg/flight/thrust"]}
    isp = sc.config.chaser.thruster.isp_s
    for r, m in zip(recs, stopped):
        c = cmds[r.burn_id]
        assert r.dv_m_s == m.dv_m_s and r.mass_kg == m.mass_kg
        assert (r.start_ns, r.stop_ns, r.thrust_n, r.isp_s) == (c.start_ns, c.stop_ns, c.thrust_n, isp)
        e = [0.0, 0.0, 0.0]
        e["RSW".index(c.axis)] = float(c.sign)
        assert r.thrust_rsw_unit == tuple(e)
        # constant thrust: mass flow F / (Isp g0) over the firing
        assert r.mass_start_kg - r.mass_kg == pytest.approx(
            c.thrust_n * (c.stop_ns - c.start_ns) / 1e9 / (isp * G0_M_S2), rel=1e-9)
    assert s["total_dv_mps"] == pytest.approx(_rocket_dv(sc, log), rel=1e-9)

    # an older log (no truth records): the thruster's events give the same firings here
    old = logdata._burns(list(cmds.values()), log["epg/sim/thruster"], [])
    new = logdata._burns(list(cmds.values()), log["epg/sim/thruster"], recs)
    assert [dataclasses.astuple(b) for b in old] == [dataclasses.astuple(b) for b in new]


def test_the_records_are_the_same_over_zenoh_as_in_process(tmp_path):
    """Real processes over zenoh (faked time) and the in-process run: the same truth records and
    thruster events, payload for payload, in the same order (short_setup fires within 1.5 days)."""
    import subprocess
    import sys

    from tools.runtime.mcap_io import iter_raw

    logs = []
    for mode in ("zenoh", "inproc"):
        p = subprocess.run([sys.executable, "-m", "tools.cli", "run", "short_setup", "--days", "1.5", "--seed", "7",
                            "--out", str(tmp_path / mode), "--no-report", "--quiet"]
                           + (["--in-process"] if mode == "inproc" else []),
                           capture_output=True, text=True, cwd=tmp_path, timeout=600)
        assert p.returncode == 0, p.stderr
        msgs = [(log_t, topic, json.loads(data)["seq"], data) for topic, data, log_t, _ in
                iter_raw(str(tmp_path / mode / "log.mcap")) if topic in ("epg/sim/firing", "epg/sim/thruster")]
        logs.append(sorted(msgs))    # the sim's publication sequence (seq) within each time and topic
    z, i = logs
    assert z == i and len([m for m in z if m[1] == "epg/sim/firing"]) >= 2
