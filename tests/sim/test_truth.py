"""The truth component: its messages do not depend on the grant schedule (only on commands)."""
import pytest

from interfaces import scenario
from interfaces.messages import ThrustCancelMsg, ThrustCommandMsg
from tools.runtime import composition

SHORT = scenario.default_path().parent / "short_setup.yaml"
HOUR = 3600 * 10**9


@pytest.fixture(scope="module")
def sc():
    return scenario.load(SHORT)


def _fly(sc, grants, command=None, command_at=None, precompute=True, sim=None):
    sim = composition.build_sim(sc) if sim is None else sim
    out = []
    for t in grants:
        if command is not None and t == command_at:
            sim.on_message(command)
        out += sim.update(t)
        if precompute:
            sim.precompute(grants[-1])
    return out


def _burn(sc, sent_ns, start_ns):
    return ThrustCommandMsg(sent_ns, 1, start_ns, start_ns + 600 * 10**9, "S", 1, 0.006, "u_cor")


def test_same_messages_whatever_the_grant_times(sc):
    e = sc.epoch_ns
    coarse = [e, e + 3 * HOUR]
    fine = [e + k * 7 * 60 * 10**9 for k in range(0, 26)] + [e + 3 * HOUR]
    a = _fly(sc, coarse, precompute=False)
    b = _fly(sc, fine, precompute=True)
    assert a == b and len(a) > 500


def test_a_command_for_a_time_already_integrated_rolls_back_to_the_same_truth(sc):
    e = sc.epoch_ns
    end = e + 4 * HOUR
    # Known before anything was integrated past its start ...
    early = _fly(sc, [e, e + 30 * 60 * 10**9, end], _burn(sc, e, e + 100 * 60 * 10**9), e, precompute=False)
    # ... or received after the simulator had integrated ahead past the start (rollback).
    late = _fly(sc, [e, e + 30 * 60 * 10**9, end], _burn(sc, e + 30 * 60 * 10**9, e + 100 * 60 * 10**9),
                e + 30 * 60 * 10**9, precompute=True)
    strip = [m for m in early if type(m).__name__ != "ThrusterEventMsg"]
    assert strip == [m for m in late if type(m).__name__ != "ThrusterEventMsg"]
    kinds = [m.kind for m in late if type(m).__name__ == "ThrusterEventMsg"]
    assert kinds == ["accepted", "started", "stopped"]


def test_the_truth_records_each_executed_firing_once_with_the_rocket_equation(sc):
    """Rolled back and re-integrated (work-ahead), the firing has one truth record at its stop:
    600 s at 6 mN, mass flow F / (Isp g0), delta-v Isp g0 ln(m0 / m1) along +S, as reported."""
    import math

    from interfaces.astro.constants import G0_M_S2
    from interfaces.messages import ThrusterEventMsg, TruthFiringMsg

    e = sc.epoch_ns
    cmd = _burn(sc, e + 30 * 60 * 10**9, e + 100 * 60 * 10**9)
    for late in (False, True):
        out = _fly(sc, [e, e + 30 * 60 * 10**9, e + 4 * HOUR], cmd if late else _burn(sc, e, cmd.start_ns),
                   e + 30 * 60 * 10**9 if late else e, precompute=late)
        (rec,) = [m for m in out if isinstance(m, TruthFiringMsg)]
        (stopped,) = [m for m in out if isinstance(m, ThrusterEventMsg) and m.kind == "stopped"]
        isp = sc.config.chaser.thruster.isp_s
        assert (rec.t_ns, rec.start_ns, rec.stop_ns, rec.burn_id) == (cmd.stop_ns, cmd.start_ns, cmd.stop_ns, 1)
        assert rec.mass_start_kg == sc.config.chaser.mass_kg        # nothing flew before
        assert rec.mass_start_kg - rec.mass_kg == pytest.approx(0.006 * 600 / (isp * G0_M_S2), rel=1e-9)
        assert rec.dv_m_s == pytest.approx(isp * G0_M_S2 * math.log(rec.mass_start_kg / rec.mass_kg), rel=1e-12)
        assert rec.dv_m_s == stopped.dv_m_s and rec.mass_kg == stopped.mass_kg
        assert (rec.thrust_n, rec.isp_s, rec.thrust_rsw_unit) == (0.006, isp, (0.0, 1.0, 0.0))
        assert out.index(rec) == out.index(stopped) + 1


def test_a_cancelled_firing_never_flies_even_when_integrated_ahead(sc):
    """Commanded, integrated past its start (work-ahead), then withdrawn before the start: the
    truth is that of a run without the command, and the thruster says 'cancelled'."""
    e = sc.epoch_ns
    m30, end = e + 30 * 60 * 10**9, e + 4 * HOUR
    never = _fly(sc, [e, m30, end], precompute=True)
    sim = composition.build_sim(sc)
    out = sim.update(e)
    sim.on_message(_burn(sc, e, e + 70 * 60 * 10**9))
    sim.precompute(end)
    out += sim.update(m30)
    sim.precompute(end)
    assert sim.t_end > e + 70 * 60 * 10**9         # the firing's start is integrated already
    sim.on_message(ThrustCancelMsg(m30, 1, "stale_data"))
    sim.precompute(end)
    out += sim.update(end)
    events = [m for m in out if type(m).__name__ == "ThrusterEventMsg"]
    assert [(m.kind, m.reason) for m in events] == [("accepted", ""), ("cancelled", "stale_data")]
    assert not [m for m in out if type(m).__name__ == "TruthFiringMsg"]       # nothing flew: no record
    assert [m for m in out if type(m).__name__ != "ThrusterEventMsg"] == never
    # a cancel that comes too late (or for an unknown burn) changes nothing and says so
    sim.on_message(ThrustCancelMsg(end, 7, "no_gnss"))
    (ev,) = sim.update(end + 60 * 10**9)[:1]
    assert ev.event_id == "thrust_cancel_ignored"


@pytest.mark.parametrize("change,reason", [
    ({"thrust_n": 0.0061}, "outside (0, 0.006] N"),
    ({"axis": "X"}, "invalid axis"),
    ({"start_ns": -1}, "in the past"),
    ({"stop_ns": 1000 * 10**9}, "exceeds the thruster limit"),
])
def test_the_thruster_refuses_commands_outside_its_limits_with_an_event(sc, change, reason):
    import dataclasses

    e = sc.epoch_ns
    sim = composition.build_sim(sc)
    sim.update(e)
    sim.update(e + HOUR)
    cmd = _burn(sc, e + HOUR, e + 2 * HOUR)
    fields = {k: (e + HOUR - 10**9 if k == "start_ns" else cmd.start_ns + v if k == "stop_ns" else v)
              for k, v in change.items()}
    sim.on_message(dataclasses.replace(cmd, **fields))
    out = sim.update(e + 3 * HOUR)
    refused = [m for m in out if type(m).__name__ == "ThrusterEventMsg"]
    events = [m for m in out if type(m).__name__ == "EventMsg"]
    assert [m.kind for m in refused] == ["refused"] and reason in refused[0].reason
    assert events and events[0].event_id == "thrust_refused" and events[0].severity == "warning"


def test_the_thruster_refuses_what_the_tank_cannot_give_and_overlapping_firings(sc):
    e = sc.epoch_ns
    sim = composition.build_sim(sc)
    sim.update(e)
    th = sc.config.chaser.thruster
    # 270 N s at 6 mN is 45,000 s of firing: 50 full 900-s firings empty the tank, the 51st is refused
    n_ok = int(th.total_impulse_n_s / th.thrust_n // th.max_firing_s)
    for k in range(n_ok + 1):
        start = e + HOUR + k * 1000 * 10**9
        sim.on_message(ThrustCommandMsg(e, k + 1, start, start + 900 * 10**9, "S", 1, 0.006, "u_cor"))
    sim.on_message(ThrustCommandMsg(e, 999, e + HOUR + 10 * 10**9, e + HOUR + 20 * 10**9, "W", 1, 0.006, "i_cor"))
    out = sim.update(e + 1)
    kinds = {m.burn_id: (m.kind, m.reason) for m in out if type(m).__name__ == "ThrusterEventMsg"}
    assert all(kinds[k + 1][0] == "accepted" for k in range(n_ok))
    assert kinds[n_ok + 1][0] == "refused" and "propellant" in kinds[n_ok + 1][1]
    assert kinds[999][0] == "refused" and "overlaps" in kinds[999][1]


def test_the_truth_is_a_component_with_the_work_ahead_hook(sc):
    from interfaces.component import Component, WorksAhead

    sim = composition.build_sim(sc)
    assert isinstance(sim, Component) and isinstance(sim, WorksAhead)
    assert sim.prop["target"].env is sim.prop["chaser"].env   # one environment per run


def test_batched_relative_states_equal_the_single_state_function_bit_for_bit():
    import numpy as np

    from sim.truth import relative_state, relative_states

    rng = np.random.default_rng(5)
    yt = np.c_[rng.normal(0, 4e6, (200, 3)), rng.normal(0, 4e3, (200, 3))]
    yc = yt + np.c_[rng.normal(0, 2e3, (200, 3)), rng.normal(0, 2.0, (200, 3))]
    rel_r, rel_v, rng_m = relative_states(yt, yc)
    for k in range(200):
        one = relative_state(0, yt[k], yc[k])
        assert (one.r_chaser_target_rsw_m, one.v_chaser_target_rsw_m_s, one.range_m) == \
            (tuple(rel_r[k]), tuple(rel_v[k]), rng_m[k])



def test_row_cross_products_equal_numpy_cross_bit_for_bit():
    import numpy as np

    from sim.truth import _rows_cross

    rng = np.random.default_rng(11)
    a = np.c_[rng.normal(0, 7e6, (500, 3))]
    b = np.c_[rng.normal(0, 7e3, (500, 3))]
    assert np.array_equal(_rows_cross(a, b), np.cross(a, b))
    assert np.array_equal(_rows_cross(b, a), -np.cross(a, b))   # antisymmetric, exactly (same products)


def test_row_rsw_matrices_equal_rsw_matrix_bit_for_bit():
    """rsw_matrix, built from components, is bit for bit the np.cross / np.linalg.norm form
    (for one state and for rows), and a rotation."""
    import numpy as np

    from interfaces.astro.frames import rsw_matrix

    def reference(r, v):
        rh = r / np.linalg.norm(r, axis=-1, keepdims=True)
        h = np.cross(r, v)
        wh = h / np.linalg.norm(h, axis=-1, keepdims=True)
        return np.stack([rh, np.cross(wh, rh), wh], axis=-2)

    rng = np.random.default_rng(13)
    one_r, one_v = rng.normal(0, 7e6, 3), rng.normal(0, 7e3, 3)
    assert np.array_equal(rsw_matrix(one_r, one_v), reference(one_r, one_v))
    for n in (1, 6, 60, 500):
        r = rng.normal(0, 7e6, (n, 3))
        v = rng.normal(0, 7e3, (n, 3))
        m = rsw_matrix(r, v)
        assert np.array_equal(m, reference(r, v))
        # rows of a rotation: orthonormal to rounding (a real frame, not only the same numbers)
        np.testing.assert_allclose(np.matmul(m, m.transpose(0, 2, 1)), np.broadcast_to(np.eye(3), (n, 3, 3)),
                                   rtol=0, atol=1e-14)


def test_bodies_prepared_where_the_truth_is_integrated_give_the_same_bytes_and_none_is_left(sc):
    """The zenoh simulator encodes the message bodies on its worker thread (codec.prepare): the
    bytes are those of encoding at publication, through a rollback, and what a rollback drops
    is forgotten (only the messages still held keep a body)."""
    from interfaces import codec

    e = sc.epoch_ns
    m30, end = e + 30 * 60 * 10**9, e + 4 * HOUR
    plain = _fly(sc, [e, m30, end], _burn(sc, m30, e + 100 * 60 * 10**9), m30)
    codec._prepared.clear()
    sim = composition.build_sim(sc)
    sim.prepare_bodies = True
    prepared = _fly(sc, [e, m30, end], _burn(sc, m30, e + 100 * 60 * 10**9), m30, sim=sim)
    assert [codec.encode(m, 3, end) for m in prepared] == [codec.encode(m, 3, end) for m in plain]
    assert len(prepared) > 500
    assert set(codec._prepared) == {id(m) for m in sim._pending}
    codec._prepared.clear()


def test_a_preview_is_what_the_next_update_gives_and_releases_nothing(sc):
    """Provisional grants (tools.runtime.node.SimNode) preview held messages: the very objects
    ``update`` then gives, with nothing released or changed; no preview past the integrated
    truth, before the first grant or while events wait to be sent."""
    from tools.runtime.work_ahead import AheadOnThread

    e = sc.epoch_ns
    sim = composition.build_sim(sc)
    sim.work_ahead_ns = 4 * HOUR
    assert sim.preview(e) is None                   # the first grant (its epoch states) is not held
    sim.update(e)
    sim.precompute(e + 4 * HOUR)
    assert sim.preview(sim.integrated_ns()) is None  # not integrated past it
    t1, t2 = e + 30 * 60 * 10**9, e + 90 * 60 * 10**9
    first, both = sim.preview(t1), sim.preview(t2)
    assert len(first) > 30 and both[:len(first)] == first and all(m.t_ns <= t2 for m in both)
    got = sim.update(t1)
    assert len(got) == len(first) and all(a is b for a, b in zip(got, first))
    assert [m for m in sim.update(t2)] == both[len(first):]
    sim.on_message(_burn(sc, t2, t2 + 600 * 10**9))  # an event to send (accepted): update gives it first
    assert sim.preview(t2 + HOUR) is None
    ahead = AheadOnThread(composition.build_sim(sc))
    try:
        ahead.update(e)
        ahead.precompute(e + 4 * HOUR)
        ahead.join()
        assert len(ahead.preview(t1)) == len(first)   # (a preview never waits for the worker)
    finally:
        ahead.close()
