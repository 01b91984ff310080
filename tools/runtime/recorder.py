"""The recorder: every ``epg/**`` message into one MCAP file, and the proof nothing was lost.

Transport callbacks only enqueue (a slow disk must never block zenoh, whose blocked puts
eventually close the link and lose messages silently); a writer thread drains the queue
into MCAP. At the run end the per-topic counts written are compared with the totals every
publisher reported (carried by the simulator's RunEnd message): any difference fails the
run loudly.
"""
from __future__ import annotations

import json
import queue
import threading

from interfaces import codec, topics
from tools.runtime.mcap_io import McapLogWriter


class CountMismatch(RuntimeError):
    pass


class Recorder:
    def __init__(self, path: str, manifest: dict[str, str] | None = None, threaded: bool = True) -> None:
        self.writer = McapLogWriter(path, manifest)
        self.threaded = threaded
        self.run_end = None
        self.error: BaseException | None = None
        if threaded:
            self._q: queue.SimpleQueue = queue.SimpleQueue()
            self._thread = threading.Thread(target=self._drain, name="mcap-writer", daemon=True)
            self._thread.start()

    # transport callback: enqueue only
    def on_payload(self, topic: str, payload: bytes) -> None:
        if self.threaded:
            self._q.put((topic, payload))
        else:
            self._write(topic, payload)

    def _write(self, topic: str, payload: bytes) -> None:
        self.writer.write(topic, payload)
        if topic == topics.RUN_END:
            self.run_end = codec.decode(topic, payload)[0]

    def _drain(self) -> None:
        try:
            while True:
                item = self._q.get()
                if item is None:
                    return
                self._write(*item)
        except BaseException as exc:  # noqa: BLE001 - reported by close()
            self.error = exc

    def pending(self) -> int:
        return self._q.qsize() if self.threaded else 0

    def counts_match(self) -> bool:
        return self.run_end is not None and self.writer.counts == self.run_end.published

    def close(self, extra_metadata: dict | None = None) -> dict:
        """Stop writing, add the count check as metadata, finish the file. Returns the check."""
        if self.threaded:
            self._q.put(None)
            self._thread.join()
        if self.error:
            raise self.error
        expected = self.run_end.published if self.run_end else {}
        written = dict(sorted(self.writer.counts.items()))
        diff = {t: {"published": expected.get(t, 0), "recorded": written.get(t, 0)}
                for t in sorted(set(expected) | set(written)) if expected.get(t, 0) != written.get(t, 0)}
        check = {
            "run_end_status": self.run_end.status if self.run_end else "missing",
            "run_end_reason": self.run_end.reason if self.run_end else "no RunEnd message was recorded",
            "recorded": written,
            "published": dict(sorted(expected.items())),
            "differences": diff,
            "sequence_gaps": self.writer.gaps,
            "ok": bool(self.run_end) and not diff and not self.writer.gaps,
        }
        self.writer.add_metadata("count_check", {k: json.dumps(v) for k, v in check.items()})
        if extra_metadata:
            self.writer.add_metadata("run", extra_metadata)
        self.writer.close()
        return check


def describe_mismatch(check: dict) -> str:
    if check["ok"]:
        return "ok"
    if check["run_end_status"] == "missing":
        return "no RunEnd message was recorded: the run did not finish"
    parts = [f"{t}: published {d['published']}, recorded {d['recorded']}" for t, d in check["differences"].items()]
    parts += check["sequence_gaps"]
    return "; ".join(parts[:6]) + (" ..." if len(parts) > 6 else "")
