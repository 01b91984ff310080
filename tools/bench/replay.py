"""Replay benchmark: log reading (iter_raw + decode) and `--fast` republishing to a live zenoh subscriber."""
from __future__ import annotations

import threading
import time

NAME = "replay"
HELP = "log reading (iter_raw + decode) and replay --fast to a live zenoh subscriber: messages per second"
DAYS = 2.0


def run(args) -> dict:
    from interfaces import codec
    from tools.bench import in_process_run
    from tools.runtime.mcap_io import iter_raw
    from tools.runtime.replay import republish, selected
    from tools.cli.runargs import free_port
    from tools.runtime.zenoh_bus import ZenohBus

    with in_process_run(DAYS, command_line=["epg", "bench", "replay"]) as (_, tmp, _):
        log = str(tmp / "log.mcap")

        t0 = time.perf_counter()
        n_raw = sum(1 for _ in iter_raw(log))
        raw_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        n_dec = 0
        for topic, payload, _, _ in iter_raw(log):
            codec.decode(topic, payload)
            n_dec += 1
        dec_s = time.perf_counter() - t0

        port = free_port()
        got = [0]
        done = threading.Event()
        with ZenohBus("bench-replay", "router", port) as pub:
            pub.watch_alive()
            with ZenohBus("bench-sub", "client", port) as sub:
                def on(topic, payload):
                    got[0] += 1
                    if got[0] >= n_raw:
                        done.set()

                sub.subscribe("epg/**", on)
                sub.announce()
                if pub.wait_alive({"bench-sub"}, timeout_s=10.0):
                    raise RuntimeError("bench subscriber did not come up")
                time.sleep(0.2)  # let the subscription reach the router
                # 1: what `epg replay --fast` does (read the log while publishing)
                t0 = time.perf_counter()
                republish(selected(log), pub.publish)
                done.wait(60.0)
                e2e_s = time.perf_counter() - t0
                e2e_got = got[0]
                # 2: publishing alone (messages read beforehand)
                got[0] = 0
                done.clear()
                msgs = list(selected(log))
                t0 = time.perf_counter()
                st = republish(msgs, pub.publish)
                pub_s = time.perf_counter() - t0
                done.wait(60.0)
                recv_s = time.perf_counter() - t0
    return {
        "log": f"ep_gemini, first {DAYS:g} days, {n_raw} messages",
        "read iter_raw (msg/s)": round(n_raw / raw_s),
        "read iter_raw + decode (msg/s)": round(n_dec / dec_s),
        "replay --fast, read + publish, all received (msg/s)": round(e2e_got / e2e_s),
        "publish only, pre-read (msg/s)": round(st.messages / pub_s),
        "publish only, all received (msg/s)": round(got[0] / recv_s),
        "subscriber received (both passes)": f"{e2e_got}/{n_raw}, {got[0]}/{n_raw}",
    }
