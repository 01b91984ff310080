"""GNSS measurement model: white Gaussian noise of the stated sigma, outages, split-invariant draws."""
import numpy as np

from sim.sensors.gnss import GnssReceivers

T0 = 1_717_200_000 * 10**9
STEP = 60 * 10**9


def _receivers(seed=7, outages=()):
    rngs = {n: np.random.Generator(np.random.PCG64(seed + k)) for k, n in enumerate(("target", "chaser"))}
    return GnssReceivers(60.0, 5.0, 0.05, list(outages), rngs)


def test_noise_has_the_stated_sigma_and_no_bias():
    n = 20_000
    truth = np.tile([7.0e6, 0.0, 0.0, 0.0, 7.5e3, 0.0, 4.0], (n, 1))
    fixes = _receivers().measure("chaser", [T0 + k * STEP for k in range(n)], truth)
    r = np.array([f.r_gcrf_m for _, f in fixes]) - truth[:, :3]
    v = np.array([f.v_gcrf_m_s for _, f in fixes]) - truth[:, 3:6]
    # sample sigma of n normals: relative standard error 1/sqrt(2n) = 0.5 %; allow 4 of them
    np.testing.assert_allclose(r.std(axis=0), 5.0, rtol=0.02)
    np.testing.assert_allclose(v.std(axis=0), 0.05, rtol=0.02)
    assert np.all(np.abs(r.mean(axis=0)) < 4 * 5.0 / np.sqrt(n))
    assert abs(np.corrcoef(r[:, 0], v[:, 0])[0, 1]) < 4 / np.sqrt(n)
    assert fixes[0][1].sigma_pos_m == 5.0 and fixes[0][1].sigma_vel_m_s == 0.05


def test_outage_gives_no_fix_for_that_spacecraft_only():
    times = [T0 + k * STEP for k in range(10)]
    truth = np.zeros((10, 7))
    g = _receivers(outages=[(times[3], times[6], "chaser")])
    assert [j for j, _ in g.measure("chaser", times, truth)] == [0, 1, 2, 6, 7, 8, 9]
    assert [j for j, _ in g.measure("target", times, truth)] == list(range(10))
    both = _receivers(outages=[(times[0], times[5], "both")])
    assert [j for j, _ in both.measure("target", times, truth)] == [5, 6, 7, 8, 9]


def test_draws_do_not_depend_on_how_the_fixes_are_batched_and_rollback_repeats_them():
    times = [T0 + k * STEP for k in range(10)]
    truth = np.zeros((10, 7))
    one = [f for _, f in _receivers().measure("target", times, truth)]
    g = _receivers()
    saved = g.rng_states()
    two = [f for _, f in g.measure("target", times[:4], truth[:4])] + \
          [f for _, f in g.measure("target", times[4:], truth[4:])]
    assert one == two
    g.restore_rng_states(saved)
    assert [f for _, f in g.measure("target", times, truth)] == one
