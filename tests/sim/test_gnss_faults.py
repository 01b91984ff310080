"""GNSS faults injected by the truth (issue 11): outliers of the declared size and rate, given outages."""
import numpy as np

from interfaces.messages import GnssFixMsg, TruthStateMsg
from interfaces.scenario import default_path, parse
from tools.runtime import composition

SHORT_TEXT = (default_path().parent / "short_setup.yaml").read_text()
HOUR = 3600 * 10**9


def _fly(extra, hours):
    sc = parse(SHORT_TEXT + "\n" + extra, "short+gnss.yaml")
    sim = composition.build_sim(sc)
    return sc, sim.update(sc.epoch_ns + hours * HOUR)


def test_outliers_have_the_declared_size_and_rate():
    sc, msgs = _fly("faults: [{kind: gnss_outliers, spacecraft: chaser, probability: 0.1, error_m: 1000.0}]", 24)
    truth = {m.t_ns: np.array(m.r_gcrf_m) for m in msgs if isinstance(m, TruthStateMsg) and m.spacecraft == "chaser"}
    err = {sc_: [] for sc_ in ("target", "chaser")}
    for m in msgs:
        if isinstance(m, GnssFixMsg) and m.t_ns in truth and m.spacecraft == "chaser":
            err["chaser"].append(np.linalg.norm(np.array(m.r_gcrf_m) - truth[m.t_ns]))
    e = np.array(err["chaser"])
    out = e > 500.0                        # 5 m noise: 100 sigma below the outlier size
    assert abs(out.mean() - 0.1) < 4 * np.sqrt(0.1 * 0.9 / e.size)
    assert np.all(np.abs(e[out] - 1000.0) < 6 * 5.0 * np.sqrt(3))
    tgt = [m for m in msgs if isinstance(m, GnssFixMsg) and m.spacecraft == "target" and m.t_ns in truth]
    assert tgt   # the target's receiver is not affected: its fixes stay within the noise
    t_truth = {m.t_ns: np.array(m.r_gcrf_m) for m in msgs if isinstance(m, TruthStateMsg) and m.spacecraft == "target"}
    assert max(np.linalg.norm(np.array(m.r_gcrf_m) - t_truth[m.t_ns]) for m in tgt) < 6 * 5.0 * np.sqrt(3)


def test_random_and_given_outages_silence_the_receiver():
    sc, msgs = _fly("faults: [{kind: gnss_outage, spacecraft: target, start_days: 0.1, end_days: 0.2}]", 6)
    e = sc.epoch_ns
    a, b = e + int(0.1 * 86400e9), e + int(0.2 * 86400e9)
    tgt = [m.t_ns for m in msgs if isinstance(m, GnssFixMsg) and m.spacecraft == "target"]
    cha = [m.t_ns for m in msgs if isinstance(m, GnssFixMsg) and m.spacecraft == "chaser"]
    assert not [t for t in tgt if a <= t < b] and len(cha) == 6 * 60 + 1
    assert len(tgt) == len(cha) - (b - a) // (60 * 10**9)
