"""One-process run: the same components and nodes over the in-memory bus.

Used for fast tests and Monte Carlo. It produces the same messages, byte for byte, as the
three-process zenoh run of the same scenario and seed (tests/integration checks this).
"""
from __future__ import annotations

import pathlib
import time
from typing import Callable, Iterable

from interfaces import manifest as manifest_mod
from interfaces import topics
from interfaces.bus import InMemoryBus
from interfaces.scenario import Scenario
from tools.runtime import composition
from tools.runtime.mcap_io import MemoryLogWriter
from tools.runtime.node import ParticipantNode, SimNode
from tools.runtime.recorder import Recorder


def run_in_process(scenario: Scenario, out_dir: str | pathlib.Path, command_line: list[str] | None = None,
                   progress: Callable[[int, int, int], None] | None = None, record: bool = True,
                   memory_topics: Iterable[str] | None = None) -> dict:
    """Run a scenario in this process; write OUT/log.mcap. Returns run facts (counts, steps, wall time).

    ``memory_topics``: write no file; the recorder (the same count check) keeps only these
    topics' payloads and the metadata in memory, returned as ``facts["log_parts"]`` in the form
    of ``mcap_io.read_log`` (for a campaign run whose log would be deleted unread).
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall0 = time.perf_counter()
    bus = InMemoryBus()
    recorder = None
    if record:
        manifest = manifest_mod.build(scenario, command_line, mode="in-process")
        mem = None if memory_topics is None else MemoryLogWriter(manifest, memory_topics)
        recorder = Recorder(None if mem else str(out / "log.mcap"), manifest, threaded=False,
                            validate=False, writer=mem)  # only this process's encoder publishes here
        bus.subscribe(topics.ROOT, recorder.on_payload)
    parts = [ParticipantNode(composition.build_participant(n, scenario), bus) for n in composition.PARTICIPANTS]
    simnode = SimNode(composition.build_sim(scenario), bus, list(composition.PARTICIPANTS), scenario.epoch_ns,
                      scenario.end_ns, composition.HEARTBEAT_NS,
                       consumed_topics=composition.consumed_topics())
    try:
        while True:
            grant = simnode.grant()
            if grant is None:
                break
            for p in parts:
                p.grants.popleft()
                p.handle_grant(grant)
            if progress:
                progress(grant.t_ns - scenario.epoch_ns, scenario.end_ns - scenario.epoch_ns, grant.step)
    except KeyboardInterrupt:  # Ctrl-C: finish the log with what was recorded, then stop
        if recorder:
            recorder.close(interrupted="interrupted (SIGINT) in the in-process run")
        raise
    wall = time.perf_counter() - wall0
    facts = {"steps": simnode.step_no, "wall_s": wall, "published": simnode.run_end.published,
             "sim_days": (scenario.end_ns - scenario.epoch_ns) / 86400e9}
    if recorder:
        check = recorder.close({"wall_s": f"{wall:.3f}", "steps": str(simnode.step_no)})
        facts["count_check"] = check
        if memory_topics is not None:
            facts["log_parts"] = recorder.writer.log_parts()
    return facts
