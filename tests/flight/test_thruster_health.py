"""flight.thruster_health: planned element changes from the Gauss equations, efficiency estimates from
noisy synthetic innovations, and the suspect / probe / recover logic.

The synthetic "measured" chaser is the onboard state with the firing flown at ``eta`` times its
booked acceleration, plus Gaussian noise of a known sigma on each element: the estimator must
find ``eta`` within a few of its own sigmas and classify the firing by ``INEFFECTIVE_ETA``.
"""
import math

import numpy as np
import pytest

from flight import thruster_health as H
from flight.orbit import MeanState, apply_burn, mean_motion, propagate, secular_rates

S = 1_000_000_000
A = 6925.0e3
I = math.radians(97.5)
F = 0.006 / 4.0                      # thrust acceleration (m/s^2)
N = mean_motion(A)
V = N * A


def _state(t_ns=0):
    return MeanState(t_ns, A, 2e-4, -1e-4, I, 0.3, 0.7)


def _booked(burn_id, start_ns, dur_s, axis, sign=1, eta=1.0, s0=None):
    """(booked firing at full acceleration, the state it really leaves at eta times it)."""
    s0 = propagate(s0 or _state(), start_ns)
    stop = start_ns + dur_s * S
    booked = H.BookedFiring(burn_id, start_ns, stop, apply_burn(s0, start_ns, stop, sign * F, axis),
                            propagate(s0, stop))
    real = apply_burn(s0, start_ns, stop, sign * eta * F, axis)
    return booked, real


def _innovation(real, predicted, t_ns, rng, sigma):
    """Measured (real + noise) minus predicted, relative-element tuple at t_ns; sigma tuple (SI)."""
    r, p = propagate(real, t_ns), propagate(predicted, t_ns)
    d = (r.a_m - p.a_m, r.ex - p.ex, r.ey - p.ey, r.i_rad - p.i_rad, r.raan_rad - p.raan_rad, r.u_rad - p.u_rad)
    return tuple(x + s * rng.standard_normal() for x, s in zip(d, sigma))


SIGMA = (8.0, 8.0 / A, 8.0 / A, 8.0 / A, 8.0 / A, 1e-6)      # ~8 m per element: the ground's mean-a scatter


def test_planned_change_of_an_along_track_firing_is_the_gauss_closed_form():
    """da = 2 f T / n, a |de| = (2 f T / n) sinc(nT/2); cross-track a |di| = (f T / n) sinc(nT/2)."""
    T = 900
    b, _ = _booked(1, 3600 * S, T, "S")
    z = b.planned_change_m(b.stop_ns)
    sinc = math.sin(N * T / 2) / (N * T / 2)
    assert z[0] == pytest.approx(2 * F * T / N, rel=2e-3)               # e-term of the finite arc: ~e
    assert math.hypot(z[1], z[2]) == pytest.approx(2 * F * T / N * sinc, rel=1e-6)
    assert z[3] == 0.0 and abs(z[4]) < 2.0           # only the node's J2 drift of the higher orbit
    w, _ = _booked(2, 3600 * S, T, "W")
    zw = w.planned_change_m(w.stop_ns)
    assert math.hypot(zw[3], zw[4]) == pytest.approx(F * T / N * sinc, rel=1e-6)
    assert zw[0] == 0.0 and math.hypot(zw[1], zw[2]) < 1e-6 * abs(zw[3]) + 1e-9


def test_efficiency_is_found_within_its_sigma_and_classified():
    rng = np.random.default_rng(11)
    t_check = 4 * 3600 * S
    for eta_true in (0.0, 0.15, 0.7, 1.0, 1.1):
        for axis in ("S", "W", "R"):
            b, real = _booked(1, 3600 * S, 900, axis, eta=eta_true)
            d = _innovation(real, b.with_burn, t_check, rng, SIGMA)
            P = b.planned_change_m(t_check)
            sig = np.hypot(H.sigma_m(SIGMA, A, I), H.MODEL_SIGMA_M)
            eta, s_eta, _ = H.estimate_efficiency(H.relative_change_m(d, A, I), P, sig)
            assert s_eta[0] < 0.1
            assert abs(eta[0] - eta_true) < 4 * s_eta[0] + 0.01, (axis, eta_true, eta[0], s_eta[0])
            assert (eta[0] >= H.INEFFECTIVE_ETA) == (eta_true >= H.INEFFECTIVE_ETA)


def test_two_orthogonal_firings_are_judged_apart_and_a_series_together():
    """A cross-track and an along-track firing change different elements: one misfired, one did
    not, each is found; two along-track firings of one series are parallel: one common eta."""
    rng = np.random.default_rng(5)
    s0 = _state()
    w, w_real = _booked(1, 3600 * S, 900, "W", eta=1.0, s0=s0)
    s, s_real = _booked(2, 3600 * S + 6500 * S, 900, "S", eta=0.0, s0=w.with_burn)
    # the truth: W flown, S not; the prediction: both
    t_check = s.stop_ns + 3 * 3600 * S
    real = propagate(w_real, s.stop_ns)
    d = _innovation(real, s.with_burn, t_check, rng, SIGMA)
    P = np.column_stack([w.planned_change_m(t_check), s.planned_change_m(t_check)])
    sig = np.hypot(H.sigma_m(SIGMA, A, I), H.MODEL_SIGMA_M)
    eta, s_eta, group = H.estimate_efficiency(H.relative_change_m(d, A, I), P, sig)
    assert group[0] != group[1]
    assert eta[0] == pytest.approx(1.0, abs=4 * s_eta[0]) and eta[1] == pytest.approx(0.0, abs=4 * s_eta[1])
    period = 2 * math.pi / secular_rates(A, 0.0, 0.0, I)[2]     # one orbit later: the same place in u
    b1, _ = _booked(1, 3600 * S, 900, "S")
    b2, _ = _booked(2, b1.start_ns + round(period * S), 900, "S", s0=b1.with_burn)
    t = b2.stop_ns + 3600 * S
    inn = -(b1.planned_change_m(t) + b2.planned_change_m(t))          # neither flew
    eta, s_eta, group = H.estimate_efficiency(inn, np.column_stack([b1.planned_change_m(t), b2.planned_change_m(t)]),
                                              np.full(5, 10.0))
    assert group[0] == group[1] and eta == pytest.approx([0.0, 0.0], abs=0.02)


def _health_inputs(b, real, t_check, rng):
    d = _innovation(real, b.with_burn, t_check, rng, SIGMA)
    return dict(epoch_ns=t_check, d_rel=d, a_m=A, i_rad=I, sigma_rel=SIGMA)


def test_three_ineffective_firings_make_the_thruster_suspect_then_probes_back_off_and_recover():
    rng = np.random.default_rng(2)
    h = H.ThrusterHealth()
    t = 3600 * S
    ids = []
    for k in range(1, 4):       # a thruster that believes it fired: reports 100 %, the orbit shows nothing
        b, real = _booked(k, t, 900, "S", eta=0.0, s0=propagate(_state(), t))
        h.on_commanded(k, t)
        h.on_report(b.stop_ns, k, 1.0, b)
        t_check = b.stop_ns + 4 * 3600 * S
        h.on_innovation(t_check, **_health_inputs(b, real, t_check, rng))
        ids += [e.event_id for e in h.drain_events()]
        t = t_check + 3600 * S
    assert ids.count("burn_ineffective") == 3 and ids[-1] == "thruster_suspect" and h.suspect
    assert not h.may_plan(t) and h.may_plan(t_check + round(H.PROBE_BACKOFF_S) * S)
    # a failed probe (reported nothing) doubles the back-off
    t_probe = h.wake_ns()
    h.on_commanded(10, t_probe)
    h.on_report(t_probe + 900 * S, 10, 0.0, None)
    assert [e.event_id for e in h.drain_events()] == ["thruster_probe", "burn_ineffective", "thruster_probe_failed"]
    assert h.wake_ns() == t_probe + 900 * S + round(2 * H.PROBE_BACKOFF_S) * S
    assert not h.may_plan(t_probe + 2 * 86400 * S)
    # an effective, orbit-checked probe: recovered, firing resumes, the back-off starts again at 1 day
    t2 = h.wake_ns()
    assert h.may_plan(t2)
    b, real = _booked(11, t2, 600, "W", eta=0.95, s0=propagate(_state(), t2))
    h.on_commanded(11, t2)
    h.on_report(b.stop_ns, 11, 1.0, b)
    assert not h.may_plan(b.stop_ns)                    # nothing else fires before the probe's verdict
    h.on_innovation(b.stop_ns + 4 * 3600 * S, **_health_inputs(b, real, b.stop_ns + 4 * 3600 * S, rng))
    assert "thruster_recovered" in [e.event_id for e in h.drain_events()]
    assert not h.suspect and h.may_plan(b.stop_ns + 5 * 3600 * S) and h.backoff_s == H.PROBE_BACKOFF_S


def test_consecutive_counts_in_firing_order_and_small_firings_keep_the_report():
    rng = np.random.default_rng(3)
    h = H.ThrusterHealth()
    b1, real1 = _booked(1, 3600 * S, 900, "S", eta=1.0)
    h.on_report(b1.stop_ns, 1, 1.0, b1)                # effective, orbit verdict later
    h.on_report(b1.stop_ns + 7000 * S, 2, 0.0, None)    # misfires reported as such
    h.on_report(b1.stop_ns + 14000 * S, 3, 0.0, None)
    t_check = b1.stop_ns + 5 * 3600 * S
    h.on_innovation(t_check, **_health_inputs(b1, real1, t_check, rng))   # the older firing's late verdict
    assert h.consecutive == 2 and not h.suspect
    h.on_report(t_check, 4, 0.0, None)
    assert h.suspect
    # a firing whose planned change is below MIN_CHECK_M is not judged by the orbit
    h2 = H.ThrusterHealth()
    small, real = _booked(5, 3600 * S, 10, "S", eta=0.0)
    assert np.linalg.norm(small.planned_change_m(small.stop_ns)) < H.MIN_CHECK_M
    h2.on_report(small.stop_ns, 5, 1.0, small)
    h2.on_innovation(t_check, **_health_inputs(small, real, t_check, rng))
    assert [e.event_id for e in h2.drain_events()] == ["burn_unchecked"] and h2.n_ineffective == 0



def test_one_misfire_in_a_series_of_two_parallel_firings_counts_as_one_ineffective_firing():
    """Two along-track firings one orbit apart (parallel changes, one common eta); the first flew,
    the second did not: eta = 0.5 and one of the two is ineffective (the latest: which cannot be told)."""
    rng = np.random.default_rng(8)
    h = H.ThrusterHealth()
    period = 2 * math.pi / secular_rates(A, 0.0, 0.0, I)[2]
    b1, real1 = _booked(1, 3600 * S, 900, "S")
    b2, _ = _booked(2, b1.start_ns + round(period * S), 900, "S", s0=b1.with_burn)
    for b in (b1, b2):
        h.on_report(b.stop_ns, b.burn_id, 1.0, b)
    t_check = b2.stop_ns + 4 * 3600 * S
    h.on_innovation(t_check, epoch_ns=t_check, d_rel=_innovation(propagate(real1, b2.stop_ns), b2.with_burn, t_check,
                                                                 rng, SIGMA), a_m=A, i_rad=I, sigma_rel=SIGMA)
    evs = h.drain_events()
    assert [e.event_id for e in evs] == ["burn_checked", "burn_ineffective"]
    assert "eta 0.5" in evs[0].text and h.n_ineffective == 1 and h.verdicts == {1: True, 2: False}
