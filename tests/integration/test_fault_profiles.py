"""Every fault profile of scenarios/faults/ on the short scenario (issue 11): the outcome (ellipse, or a
documented safe stop), the firing rules, the events, and that no firing is commanded on stale data.

The profiles' times are for the 101-day default mission (e.g. a ground outage from day 33);
here each given fault is moved to the start of the short scenario's ellipse setup (day 0.4
or 0.5), durations kept. Every profile runs with the real processes and faked (simulated)
time (`epg run short_setup --faults ... --days D`, zenoh); one of them must also give the
flight software's messages of the in-process run, message for message.
"""
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import yaml

from interfaces.scenario import default_path, load
from tools.analysis.summary import compute_summary
from tools.cli.runargs import with_fault_profile
from tools.runtime.inprocess import run_in_process
from tools.runtime.mcap_io import read_messages

SCEN = default_path().parent
PROFILES = sorted(p.stem for p in (SCEN / "faults").glob("*.yaml"))
#: profile -> (day the given faults move to, days flown)
SHORT = {"thruster_degraded": (0.0, 6.0), "ground_outage_3d": (0.4, 6.0), "gnss_outages": (0.5, 4.0),
         "differential_drag": (None, 3.0), "misfires": (None, 5.0), "link_errors": (None, 4.0),
         "thruster_loss": (0.5, 3.0), "attitude_drag": (None, 3.0), "gnss_outliers": (None, 3.0)}
ORBIT_S = 2 * math.pi * math.sqrt((6925.68e3) ** 3 / 3.986004418e14)
DAY_NS = 86400 * 10**9


def shifted_profile(name: str, start_days, folder: pathlib.Path) -> pathlib.Path:
    raw = yaml.safe_load((SCEN / "faults" / f"{name}.yaml").read_text())
    for f in raw["faults"]:
        if start_days is not None and "start_days" in f:
            off = start_days - f["start_days"]
            f["start_days"] += off
            if "end_days" in f:
                f["end_days"] += off
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_every_profile_has_a_short_case():
    assert set(PROFILES) == set(SHORT)
    assert {"thruster_degraded", "ground_outage_3d", "gnss_outages", "differential_drag", "misfires"} <= set(PROFILES)


class Run:
    def __init__(self, out: pathlib.Path, sc) -> None:
        self.sc = sc
        self.summary = compute_summary(str(out / "log.mcap"))
        self.log: dict = {}
        for topic, msg, _ in read_messages(str(out / "log.mcap")):
            self.log.setdefault(topic, []).append(msg)

    def events(self, source: str, event_id: str | None = None) -> list:
        return [m for m in self.log.get(f"epg/{source}/event", []) if event_id is None or m.event_id == event_id]

    def day(self, t_ns: int) -> float:
        return (t_ns - self.sc.epoch_ns) / DAY_NS

    def stopped(self) -> list:
        return [m for m in self.log.get("epg/sim/thruster", []) if m.kind == "stopped"]


def _fly(name: str, tmp: pathlib.Path) -> Run:
    """The profile on the short scenario with the real processes over zenoh and faked time
    (`epg run short_setup --faults PROFILE --days D`): what a user runs."""
    start, days = SHORT[name]
    prof = shifted_profile(name, start, tmp)
    p = subprocess.run([sys.executable, "-m", "tools.cli", "run", "short_setup", "--faults", str(prof), "--days",
                        str(days), "--out", str(tmp / "run"), "--no-report", "--quiet"], capture_output=True,
                       text=True, cwd=tmp, timeout=900)
    assert p.returncode == 0, p.stderr
    sc = with_fault_profile(load(SCEN / "short_setup.yaml"), str(prof)).with_overrides(days=days)
    return Run(tmp / "run", sc)


@pytest.fixture(scope="module", params=PROFILES)
def run(request, tmp_path_factory):
    return request.param, _fly(request.param, tmp_path_factory.mktemp(request.param))


def test_rules_kept_faults_logged_and_no_firing_on_stale_data(run):
    name, r = run
    s = r.summary
    assert s["max_burn_s"] <= 900.0
    assert s["min_gap_between_burns_s"] is None or s["min_gap_between_burns_s"] >= ORBIT_S
    assert s["min_soc"] >= 0.3
    assert len(r.events("sim", "fault_planned")) == len(r.sc.data["faults"])
    # every command: uplinked elements younger than the stale limit (from their contact epoch),
    # and a chaser GNSS fix younger than two orbits (the flight software's timing rule)
    latency_ns = round(r.sc.data["ground"]["processing_latency_s"] * 1e9)
    limit_ns = round(r.sc.data["flight"]["stale_data_limit_min"] * 60e9)
    frames = {f.frame_seq: f for f in r.log.get("epg/ground/uplink", [])}
    accepted = [frames[x.frame_seq].t_ns - latency_ns for x in r.log.get("epg/flight/tc_response", []) if x.accepted]
    fixes = [f.t_ns for f in r.log["epg/sim/gnss/chaser"]]
    for cmd in r.log.get("epg/flight/thrust", []):
        epochs = [t for t in accepted if t <= cmd.t_ns]
        assert epochs and cmd.t_ns - max(epochs) <= limit_ns, (name, r.day(cmd.t_ns))
        assert cmd.t_ns - max(t for t in fixes if t <= cmd.t_ns) <= 2 * 5736 * 10**9, (name, r.day(cmd.t_ns))
    # ...and still so when it starts: a firing whose inputs went stale before its start was withdrawn
    cmds = {c.burn_id: c for c in r.log.get("epg/flight/thrust", [])}
    for ev in r.log.get("epg/sim/thruster", []):
        if ev.kind == "started":
            epochs = [t for t in accepted if t <= cmds[ev.burn_id].t_ns]
            assert ev.t_ns - max(epochs) <= limit_ns, (name, r.day(ev.t_ns))
            assert ev.t_ns - max(t for t in fixes if t <= ev.t_ns) <= 2 * 5736 * 10**9, (name, r.day(ev.t_ns))


def test_outcome(run):
    name, r = run
    s = r.summary
    stopped = r.stopped()
    injected = r.events("sim", "fault_injected")
    if name == "thruster_degraded":
        # 70 % of the commanded level from day 0: every firing's truth delta-v is 0.7 F t / m
        assert s["ellipse_established"], s["phase_end_days"]
        starts = {m.burn_id: m.t_ns for m in r.log["epg/sim/thruster"] if m.kind == "started"}
        for m in stopped:
            dur = (m.t_ns - starts[m.burn_id]) / 1e9
            assert m.dv_m_s == pytest.approx(0.7 * 0.006 * dur / m.mass_kg, rel=2e-3)
        assert len(injected) == len(stopped)
    elif name == "ground_outage_3d":
        # documented safe stop: firing stops when the elements go stale, resumes with fresh ones
        a, b = r.sc.epoch_ns + 0.4 * DAY_NS, r.sc.epoch_ns + 3.4 * DAY_NS
        assert not [c for c in r.log["epg/ground/contact"] if a <= c.t_ns < b]
        (stale,) = r.events("flight", "firing_inhibited_stale_data")
        (resumed,) = r.events("flight", "firing_resumed")
        assert a < stale.t_ns < b < resumed.t_ns
        cmds = [c.t_ns for c in r.log["epg/flight/thrust"]]
        assert not [t for t in cmds if stale.t_ns <= t < resumed.t_ns]
        assert [t for t in cmds if t >= resumed.t_ns]                           # it fires again
    elif name == "gnss_outages":
        assert r.events("flight", "firing_inhibited_no_gnss") and r.events("flight", "gnss_resumed")
        assert r.events("ground", "too_few_fixes")
        drawn = r.events("sim", "gnss_outage_drawn")
        assert len(drawn) >= 2                     # ~1 a day over 4 days (Poisson)
        for ev in drawn:                           # each drawn outage silences both receivers
            lo, hi = (float(x) for x in ev.text.split("days ")[1].split("-"))
            for sc_ in ("target", "chaser"):
                assert not [f for f in r.log[f"epg/sim/gnss/{sc_}"]
                            if lo * DAY_NS + 60e9 < f.t_ns - r.sc.epoch_ns < hi * DAY_NS - 60e9]
        # the chaser's receiver is silent over the given outage
        a, b = r.sc.epoch_ns + 0.5 * DAY_NS, r.sc.epoch_ns + 1.5 * DAY_NS
        assert not [f for f in r.log["epg/sim/gnss/chaser"] if a <= f.t_ns < b]
        assert [c for c in r.log["epg/flight/thrust"] if c.t_ns > b]           # and firing resumes
    elif name == "differential_drag":
        assert s["ellipse_established"]
        assert "drag_area_m2=0.045" in r.events("sim", "fault_planned")[0].text
    elif name == "attitude_drag":
        # 1.3x the target's area between firings, 1/3 of it while firing: the ellipse is still set up
        assert s["ellipse_established"], s["phase_end_days"]
        (planned,) = r.events("sim", "fault_planned")
        assert "AttitudeDrag" in planned.text and "firing_drag_area_m2=0.01" in planned.text
        assert stopped
    elif name == "misfires":
        assert s["ellipse_established"], s["phase_end_days"]
        misfired = {int(m.text.split()[1].rstrip(":")) for m in injected if "misfire" in m.text}
        cut = {int(m.text.split()[1].rstrip(":")) for m in injected if "cut short" in m.text}
        assert misfired and cut
        cmds = {c.burn_id: c for c in r.log["epg/flight/thrust"]}
        starts = {m.burn_id: m.t_ns for m in r.log["epg/sim/thruster"] if m.kind == "started"}
        for m in stopped:
            if m.burn_id in misfired:
                assert m.dv_m_s == 0.0
            if m.burn_id in cut:
                c = cmds[m.burn_id]
                assert m.t_ns - starts[m.burn_id] == pytest.approx((c.stop_ns - c.start_ns) / 2, abs=1e9)
        # the flight software noticed each misfire and booked what was delivered: its delta-v is the truth's
        no_effect = {int(e.text.split()[1]) for e in r.events("flight", "burn_no_effect")}
        assert no_effect == misfired & {m.burn_id for m in stopped}
        assert r.log["epg/flight/telemetry"][-1].dv_used_m_s == pytest.approx(sum(m.dv_m_s for m in stopped), rel=1e-9)
    elif name == "link_errors":
        assert s["ellipse_established"]
        ground = r.events("ground", "fault_injected")
        dup = [m for m in ground if "duplicated" in m.text]
        flip = [m for m in ground if "flipped" in m.text]
        assert dup or flip
        assert s["tc_rejected"] == len(dup) + len(flip)
    elif name == "gnss_outliers":
        # the ground's gate takes out exactly the injected outliers of the target: each arc's
        # injected outliers, recomputed from the fault's counter streams (interfaces.faults,
        # as sim.sensors.gnss draws them), against the rejections
        assert s["ellipse_established"], s["phase_end_days"]
        assert r.events("ground", "gnss_outliers_rejected")
        from interfaces import faults as F
        probs = [f["probability"] for f in r.sc.data["faults"]]
        fix_t = np.array([f.t_ns for f in r.log["epg/sim/gnss/target"]])
        idx = (fix_t - r.sc.epoch_ns) // (60 * 10**9)
        hit = np.zeros(idx.size, bool)
        for k, p in enumerate(probs):
            hit |= F.counter_uniform(r.sc.seed, F.outlier_stream(k, 0), idx) < p
        injected = 0
        downlinks = {d.t_ns: d for d in r.log["epg/ground/downlink/target"]}
        for est in r.log["epg/ground/estimate/target"]:
            dl = downlinks[est.t_ns]
            arc = (fix_t >= dl.first_fix_ns) & (fix_t <= dl.last_fix_ns)
            assert est.n_fixes == arc.sum() and est.n_fixes_rejected == hit[arc].sum()   # all, and only them
            injected += hit[arc].sum()
        assert injected >= 20
        assert not r.events("flight", "gnss_fix_rejected")      # 2 km is far inside the onboard gate
    elif name == "thruster_loss":
        # the thruster is gone from day 0.5 and reports the commanded delta-v: the ellipse is not set up;
        # no firing after the loss flies; only the orbit shows it: the thruster is suspect, then
        # only probe firings go, each a back-off (>= 1 day, doubling) after the previous verdict
        assert not s["ellipse_established"]
        lost = r.sc.epoch_ns + 0.5 * DAY_NS
        starts = {m.burn_id: m.t_ns for m in r.log["epg/sim/thruster"] if m.kind == "started"}
        after = [m for m in stopped if starts[m.burn_id] >= lost]
        assert after and all(m.dv_m_s > 0.0 for m in after)                   # the thruster believes it fired
        assert all("reports the commanded" in m.text for m in injected)
        (suspect,) = r.events("flight", "thruster_suspect")
        assert suspect.severity == "error" and suspect.t_ns > lost
        judged = [e for e in r.events("flight", "burn_ineffective") if e.t_ns <= suspect.t_ns]
        assert len(judged) >= 3 and all("orbit: eta" in e.text for e in judged)      # the orbit's verdicts
        assert {int(e.text.split()[1].rstrip(":")) for e in judged} <= {m.burn_id for m in after}
        assert not r.events("flight", "thruster_recovered")
        probes = {int(e.text.split()[1].rstrip(":")): e.t_ns for e in r.events("flight", "thruster_probe")}
        late = [c for c in r.log["epg/flight/thrust"] if c.t_ns > suspect.t_ns + 900 * 10**9]
        assert late and {c.burn_id for c in late} == set(probes)               # nothing but probes
        verdicts = [suspect.t_ns] + [e.t_ns for e in r.events("flight", "thruster_probe_failed")]
        for k, c in enumerate(sorted(late, key=lambda c: c.t_ns)):
            assert c.t_ns - verdicts[k] >= 2**k * DAY_NS
        # the charging rule alone would have let a firing go every ~1.1 orbits
        assert len(late) < (r.sc.epoch_ns + SHORT[name][1] * DAY_NS - suspect.t_ns) / (2.2 * ORBIT_S * 1e9)
    else:
        raise AssertionError(f"no outcome for profile {name}")


def test_a_stuck_off_thruster_is_suspect_then_recovers_on_its_probe(tmp_path):
    """stuck_off from the start of the setup for 0.9 day, reported as no thrust: suspect after three
    empty firings, nothing fires until the probe a day later, the probe works: recovered, firing resumes."""
    prof = tmp_path / "stuck_off.yaml"
    prof.write_text("faults:\n  - {kind: stuck_off, start_days: 0.3, end_days: 1.2}\n")
    sc = with_fault_profile(load(SCEN / "short_setup.yaml"), str(prof)).with_overrides(days=2.5)
    run_in_process(sc, tmp_path / "run")
    r = Run(tmp_path / "run", sc)
    end_off = sc.epoch_ns + 1.2 * DAY_NS
    (suspect,) = r.events("flight", "thruster_suspect")
    (probe,) = r.events("flight", "thruster_probe")
    (recovered,) = r.events("flight", "thruster_recovered")
    assert suspect.t_ns < end_off < probe.t_ns < recovered.t_ns
    assert probe.t_ns - suspect.t_ns >= DAY_NS
    assert len(r.events("flight", "burn_no_effect")) == 3 and "orbit" in recovered.text
    cmds = [c.t_ns for c in r.log["epg/flight/thrust"]]
    assert len([t for t in cmds if suspect.t_ns < t <= probe.t_ns]) == 1     # the probe only
    assert [t for t in cmds if t > recovered.t_ns]                           # firing resumes
    s = r.summary
    assert s["max_burn_s"] <= 900.0 and s["min_gap_between_burns_s"] >= ORBIT_S


def test_a_profile_with_the_real_processes_and_faked_time(tmp_path):
    """ground_outage_3d from day 0.4 over 3 days, zenoh: the safe stop, and the in-process run's flight messages."""
    prof = shifted_profile("ground_outage_3d", 0.4, tmp_path)
    p = subprocess.run([sys.executable, "-m", "tools.cli", "run", "short_setup", "--faults", str(prof), "--out",
                        str(tmp_path / "zenoh"), "--no-report", "--quiet"], capture_output=True, text=True,
                       cwd=tmp_path, timeout=900)
    assert p.returncode == 0, p.stderr
    sc = with_fault_profile(load(SCEN / "short_setup.yaml"), str(prof))
    run_in_process(sc, tmp_path / "inproc")
    z, i = Run(tmp_path / "zenoh", sc), Run(tmp_path / "inproc", sc)
    (stale,) = z.events("flight", "firing_inhibited_stale_data")
    assert not z.events("flight", "firing_resumed")                           # the outage lasts past the end
    assert not [c for c in z.log["epg/flight/thrust"] if c.t_ns >= stale.t_ns]
    assert z.events("ground", "fault_injected") and z.events("sim", "fault_planned")
    for topic in ("epg/flight/thrust", "epg/flight/event", "epg/flight/telemetry", "epg/ground/uplink",
                  "epg/sim/thruster"):
        assert z.log.get(topic) == i.log.get(topic), topic
