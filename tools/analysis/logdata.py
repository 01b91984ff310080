"""One pass over a run log into numpy arrays: what the summary, the report and ``epg safety`` need.

Only the topics read here are touched (``tools.runtime.mcap_io.read_topic_payloads`` slices
them out of the chunks through the message indexes); each topic's payloads are decoded with one
``json.loads`` call. Times are the payloads' ``t_ns`` (UTC ns since 1970, the data time), never
the MCAP log time. The relative state (chaser minus target in the target's RSW frame) is
computed here from the logged truth of both spacecraft (``interfaces.astro.frames.rsw_matrix``,
the simulator's own formula), so ``epg/sim/relative`` is not read again.

Firings (:class:`Burn`) come from the truth's own record of each executed firing
(``TruthFiringMsg`` on ``epg/sim/firing``): the delta-v, thrust level and times the truth
integration really flew. The thruster's events (``epg/sim/thruster``) are its telemetry to the
flight software and may report the commanded delta-v although nothing was delivered (a
``reports: commanded`` fault). Older logs without the truth record fall back to the thruster's
'started' / 'stopped' events and the command's thrust level (right for every firing the thruster
reports honestly, i.e. every log written before that fault existed).
"""
from __future__ import annotations

import dataclasses
import json

import numpy as np

from interfaces import topics
from interfaces.astro.frames import rsw_matrix
from interfaces.messages import EventMsg, ThrustCommandMsg, ThrusterEventMsg, TruthFiringMsg
from interfaces.registry import topics_of
from interfaces.timeutil import NS_PER_DAY

EVENT_TOPICS = tuple(topics_of(EventMsg))
TOPICS = (topics.TRUTH["target"], topics.TRUTH["chaser"], topics.PHASE, topics.THRUST, topics.THRUSTER,
          topics.TRUTH_FIRING, topics.TELEMETRY, topics.TC_RESPONSE, *EVENT_TOPICS)


@dataclasses.dataclass
class Truth:
    """Logged truth of one spacecraft: GCRF position (m), velocity (m/s), mass (kg) at ``t_ns``."""

    t_ns: np.ndarray   # (n,) int64
    r_m: np.ndarray    # (n, 3)
    v_m_s: np.ndarray  # (n, 3)
    mass_kg: np.ndarray  # (n,)

    def state(self, k: int) -> np.ndarray:
        """``[r, v, mass]`` of sample k (the propagator's state vector)."""
        return np.concatenate([self.r_m[k], self.v_m_s[k], [self.mass_kg[k]]])


@dataclasses.dataclass
class Burn:
    """One executed firing: the truth's record of it (module docstring; older logs: the thruster's
    "started" / "stopped" events and the command). ``thrust_n`` is the level flown (N), ``dv_m_s``
    the delta-v delivered (m/s)."""

    burn_id: int
    start_ns: int
    stop_ns: int
    dv_m_s: float
    mass_start_kg: float
    mass_stop_kg: float
    axis: str          # R | S | W of the chaser's RSW frame
    sign: int
    thrust_n: float


class PhaseTimeline:
    """Days since the epoch and the phase at a time, for a class with ``epoch_ns`` (UTC ns),
    ``phase_changes`` ([(t_ns, from, to, reason)] in time order) and ``tm`` (telemetry field -> array)."""

    def days(self, t_ns) -> np.ndarray:
        return (np.asarray(t_ns, dtype=np.int64) - self.epoch_ns) / NS_PER_DAY

    def initial_phase(self) -> str:
        if self.phase_changes:
            return self.phase_changes[0][1]
        if len(self.tm.get("phase", [])):
            return str(self.tm["phase"][0])
        return "commissioning"

    def phase_at(self, t_ns) -> np.ndarray:
        """Phase name at each time (a change applies from its own time on)."""
        names = [self.initial_phase()] + [c[2] for c in self.phase_changes]
        times = np.array([c[0] for c in self.phase_changes], dtype=np.int64)
        idx = np.searchsorted(times, np.asarray(t_ns, dtype=np.int64), side="right")
        return np.array(names, dtype=object)[idx]


@dataclasses.dataclass
class LogData(PhaseTimeline):
    """Everything the analysis reads from a log, in SI and UTC ns."""

    manifest: dict
    metadata: dict
    epoch_ns: int
    end_ns: int | None
    truth: dict                 # "target" / "chaser" -> Truth
    phase_changes: list         # [(t_ns, from, to, reason)] in time order
    thrust: list                # ThrustCommandMsg
    thruster: list              # ThrusterEventMsg in time order
    burns: list                 # Burn (executed firings, from the truth record when logged), in start order
    tm: dict                    # telemetry field -> array (t_ns under "t_ns")
    tc_rejected: int
    burns_refused: int
    messages: int
    wall_s: float | None

    # ---------------------------------------------------------------- derived
    @property
    def scenario_name(self) -> str:
        return self.manifest.get("scenario_name", "")

    def scenario(self):
        """The scenario the run used (``interfaces.scenario.Scenario``), from the manifest; None if absent."""
        from interfaces import scenario as scenario_mod

        if "scenario_text" not in self.manifest:
            return None
        return scenario_mod.parse(self.manifest["scenario_text"], self.manifest.get("scenario_path", "<manifest>"))

    def phase_start(self, name: str) -> int | None:
        return next((c[0] for c in self.phase_changes if c[2] == name), None)

    def phase_end(self, name: str) -> int | None:
        return next((c[0] for c in self.phase_changes if c[1] == name), None)

    @property
    def rel(self) -> "Relative":
        if not hasattr(self, "_rel"):
            self._rel = relative(self.truth)
        return self._rel


@dataclasses.dataclass
class Relative:
    """Chaser minus target in the target's RSW frame at the common truth samples."""

    t_ns: np.ndarray
    r_m: np.ndarray     # (n, 3) R, S, W
    range_m: np.ndarray


def relative(truth: dict) -> Relative:
    tt, tc = truth["target"], truth["chaser"]
    common, it, ic = np.intersect1d(tt.t_ns, tc.t_ns, return_indices=True)
    m = rsw_matrix(tt.r_m[it], tt.v_m_s[it])
    d = tc.r_m[ic] - tt.r_m[it]
    rel = np.einsum("nij,nj->ni", m, d)
    return Relative(common, rel, np.linalg.norm(d, axis=1))


def _json_list(payloads: list[bytes]) -> list[dict]:
    return json.loads(b"[" + b",".join(payloads) + b"]") if payloads else []


def _messages(cls, rows: list[dict]) -> list:
    names = [f.name for f in dataclasses.fields(cls)]
    return [cls(**{n: r[n] for n in names if n in r}) for r in rows]


def _truth(rows: list[dict]) -> Truth:
    rows.sort(key=lambda d: d["t_ns"])
    n = len(rows)
    t = np.fromiter((d["t_ns"] for d in rows), dtype=np.int64, count=n)
    r = np.array([d["r_gcrf_m"] for d in rows], dtype=float).reshape(n, 3)
    v = np.array([d["v_gcrf_m_s"] for d in rows], dtype=float).reshape(n, 3)
    m = np.fromiter((d["mass_kg"] for d in rows), dtype=float, count=n)
    if n > 1 and np.any(np.diff(t) == 0):  # a re-recorded sample: keep one per time
        keep = np.concatenate([[True], np.diff(t) != 0])
        t, r, v, m = t[keep], r[keep], v[keep], m[keep]
    return Truth(t, r, v, m)


def _burns(thrust: list, thruster: list, firings: list) -> list:
    """Executed firings in start order: from the truth records when the log has any (module
    docstring), else from the thruster's 'started' / 'stopped' events (older logs)."""
    cmds = {c.burn_id: c for c in thrust}
    started, burns = {}, []
    for e in thruster:
        if e.kind == "started":
            started[e.burn_id] = e
        elif e.kind == "stopped" and e.burn_id in started and not firings:
            s = started.pop(e.burn_id)
            c = cmds.get(e.burn_id)
            burns.append(Burn(e.burn_id, s.t_ns, e.t_ns, e.dv_m_s, s.mass_kg, e.mass_kg,
                              c.axis if c else "S", c.sign if c else 1, c.thrust_n if c else 0.0))
    for f in firings:
        c = cmds.get(f.burn_id)
        # the mass the started event logged (the dense model's validated input) when there is one
        s = started.get(f.burn_id)
        burns.append(Burn(f.burn_id, f.start_ns, f.stop_ns, f.dv_m_s, s.mass_kg if s else f.mass_start_kg,
                          f.mass_kg, c.axis if c else "S", c.sign if c else 1, f.thrust_n))
    burns.sort(key=lambda b: b.start_ns)
    return burns


def load(log_path: str) -> LogData:
    """Read a log once (the topics in :data:`TOPICS`, the metadata and the message count)."""
    from tools.runtime.mcap_io import read_log

    return from_parts(*read_log(log_path, list(TOPICS)))


def from_parts(meta: dict, raw: dict[str, list[bytes]], counts: dict[str, int] | None) -> LogData:
    """:class:`LogData` from ``mcap_io.read_log``'s (metadata, payloads of :data:`TOPICS` in
    recorded order, message count per topic), read from a file or kept by the recorder."""
    man = dict(meta.get("manifest", {}))
    rows = {t: _json_list(p) for t, p in raw.items()}
    truth = {n: _truth(rows[topics.TRUTH[n]]) for n in ("target", "chaser")}
    phases = sorted(((d["t_ns"], d["from_phase"], d["to_phase"], d["reason"]) for d in rows[topics.PHASE]),
                    key=lambda c: c[0])
    thrust = sorted(_messages(ThrustCommandMsg, rows[topics.THRUST]), key=lambda c: c.t_ns)
    thruster = sorted(_messages(ThrusterEventMsg, rows[topics.THRUSTER]), key=lambda e: e.t_ns)
    tm_rows = sorted(rows[topics.TELEMETRY], key=lambda d: d["t_ns"])
    keys = [k for k in (tm_rows[-1] if tm_rows else {}) if k not in ("seq", "pub_ns")]
    tm = {k: np.array([d.get(k, 0) for d in tm_rows]) for k in keys}
    burns = _burns(thrust, thruster, _messages(TruthFiringMsg, rows.get(topics.TRUTH_FIRING, [])))
    refused = sum(1 for t in EVENT_TOPICS for d in rows[t] if str(d.get("event_id", "")).startswith("burn_refused"))
    if counts is None:  # a log without footer: count what was read
        counts = {t: len(p) for t, p in raw.items()}
    wall = next((float(rec["wall_s"]) for rec in meta.values() if "wall_s" in rec), None)
    first = min((int(tr.t_ns[0]) for tr in truth.values() if len(tr.t_ns)), default=0)
    epoch = int(man["epoch_ns"]) if "epoch_ns" in man else first
    end = int(man["end_ns"]) if "end_ns" in man else None
    return LogData(man, meta, epoch, end, truth, phases, thrust, thruster, burns, tm,
                   sum(1 for d in rows[topics.TC_RESPONSE] if not d["accepted"]), refused,
                   int(sum(counts.values())), wall)
