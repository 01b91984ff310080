"""The stuck-put watchdog (tools.runtime.stuck_put): a put that never returns ends the process in one line."""
import threading
import time

from tools.runtime.stuck_put import PutWatch, stuck_after_s


def test_a_put_under_way_past_the_limit_is_reported_once_in_one_line():
    told: list[str] = []
    done = threading.Event()

    def on_stuck(message):
        told.append(message)
        done.set()

    watch = PutWatch("sim", bound_s=3.0, on_stuck=on_stuck, stuck_s=0.2, poll_s=0.02)
    watch.begin("epg/sim/to/recorder")      # ... and never ends: zenoh's put stuck on its lock
    assert done.wait(5.0)
    time.sleep(0.1)
    assert len(told) == 1 and "\n" not in told[0]
    assert told[0].startswith("epg sim: a zenoh put to epg/sim/to/recorder has not returned for")
    assert "3 s" in told[0] and "#1876" in told[0]
    watch.close()


def test_puts_that_return_are_never_reported_however_many():
    told: list[str] = []
    watch = PutWatch("flight", bound_s=3.0, on_stuck=told.append, stuck_s=0.15, poll_s=0.01)
    t_end = time.monotonic() + 0.6
    while time.monotonic() < t_end:        # each put well inside the limit, back to back
        watch.begin("epg/flight/to/sim")
        time.sleep(0.02)
        watch.end()
    time.sleep(0.3)                        # idle between puts: nothing under way
    watch.close()
    assert told == []


def test_the_limit_leaves_room_for_the_bound_itself():
    # zenoh may hold a put for the whole bound before it closes the link: that is not stuck
    for bound_s in (0.01, 3.0, 60.0):
        assert stuck_after_s(bound_s) >= 2 * bound_s + 10


def test_the_zenoh_bus_times_every_bundle_put():
    from interfaces import topics
    from tools.cli.runargs import free_port
    from tools.runtime.zenoh_bus import ZenohBus

    told: list[str] = []
    release = threading.Event()
    with ZenohBus("sim", "router", free_port(), bundles="sim") as bus:
        real = bus._session

        class StuckSession:       # the real session, but its put waits as zenoh's did (#1876)
            def put(self, *a, **k):
                release.wait(10.0)

            def __getattr__(self, name):
                return getattr(real, name)

        bus._session = StuckSession()
        bus._put_watch = PutWatch("sim", bound_s=3.0, on_stuck=told.append, stuck_s=0.2, poll_s=0.02)
        t = threading.Thread(target=bus.publish_many, args=([(topics.CLOCK, b"{}")],), daemon=True)
        t.start()
        deadline = time.monotonic() + 5.0
        while not told and time.monotonic() < deadline:
            time.sleep(0.02)
        release.set()
        t.join(5.0)
        bus._session = real
    assert len(told) == 1 and "a zenoh put to epg/sim/to/" in told[0]


def test_a_put_that_waited_the_whole_bound_is_kept_as_given_up_and_a_shorter_one_is_not():
    watch = PutWatch("sim", bound_s=0.2, on_stuck=lambda m: None, poll_s=0.05)
    watch.begin("epg/sim/to/flight")
    time.sleep(0.05)                  # blocked, but the queue drained in time: nothing lost
    watch.end()
    assert watch.overlong is None
    watch.begin("epg/sim/to/recorder")
    time.sleep(0.2)                   # zenoh waited the bound out: it gave up on a subscriber
    watch.end()
    assert watch.overlong is not None and watch.overlong[0] == "epg/sim/to/recorder" and watch.overlong[1] >= 0.18
    watch.begin("epg/sim/to/ground")  # the first is kept
    time.sleep(0.2)
    watch.end()
    assert watch.overlong[0] == "epg/sim/to/recorder"
    watch.close()
