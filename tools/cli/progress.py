"""A terminal progress bar for long runs: simulated days done and speed-up over real time.

This is the one place (with the orchestrator's timeouts) that reads the wall clock: for
display only.
"""
from __future__ import annotations

import sys
import time


class ProgressBar:
    def __init__(self, total_days: float, label: str = "", stream=None, min_interval_s: float = 0.2) -> None:
        self.total = max(total_days, 1e-9)
        self.label = label
        self.stream = stream or sys.stderr
        self.t0 = time.monotonic()
        self.last = 0.0
        self.min_interval_s = min_interval_s
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.done_days = 0.0
        self.steps = 0

    def update(self, done_days: float, steps: int, force: bool = False) -> None:
        self.done_days, self.steps = done_days, steps
        now = time.monotonic()
        interval = self.min_interval_s if self.tty else 10.0
        if not force and now - self.last < interval:
            return
        self.last = now
        wall = max(now - self.t0, 1e-9)
        frac = min(done_days / self.total, 1.0)
        width = 30
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        speed = done_days * 86400.0 / wall
        line = (f"{self.label} [{bar}] {done_days:7.2f}/{self.total:.2f} sim days  "
                f"x{speed:,.0f} real time  {steps} grants  {wall:6.1f} s")
        if self.tty:
            self.stream.write("\r" + line)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def note(self, text: str) -> None:
        """A line of its own above the bar (which is drawn again under it)."""
        if self.tty:
            self.stream.write("\r\033[K" + text + "\n")
            self.update(self.done_days, self.steps, force=True)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self) -> None:
        self.update(self.done_days, self.steps, force=True)
        if self.tty:
            self.stream.write("\n")
        self.stream.flush()
