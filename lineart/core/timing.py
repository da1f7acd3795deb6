"""Per-stage wall-clock timings (seconds) collected into a plain dict, as ``--stats`` reports them."""

from __future__ import annotations

import time


class Clock:
    """Adds the seconds since the previous call (or since creation) to ``timings[name]``; a no-op
    without a dict."""

    def __init__(self, timings: dict[str, float] | None) -> None:
        self.timings = timings
        self.last = time.perf_counter()

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        if self.timings is not None:
            self.timings[name] = self.timings.get(name, 0.0) + now - self.last
        self.last = now


__all__ = ["Clock"]
