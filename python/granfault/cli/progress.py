"""A one-line progress display for long runs (stderr, no dependency)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


def _fmt_duration(s: float) -> str:
    s = int(max(0, s))
    return f"{s // 3600}h{s // 60 % 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class Progress:
    """Prints ``t = … / … | steps/s | particle-steps/s | extra | ETA`` on one refreshed line.

    ``total`` is the amount of work (simulated time, replicas, points ...) and ``label`` its
    name on the line (default ``"t"``); ``start_at`` is where this process starts (default 0;
    a resumed run starts at its checkpoint's time), so the ETA extrapolates the work done here,
    not the work a previous process did. ``enabled=False`` prints nothing but the final summary.
    The rates are shown when :meth:`update` is given the steps taken.
    """

    def __init__(self, total: float, *, label: str = "t", start_at: float = 0.0, enabled: bool = True,
                 stream=None):
        self.total = total
        self.start_at = start_at
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.start = time.perf_counter()
        self.done = start_at
        self._last_len = 0

    def advance(self, amount: float) -> None:
        """Add ``amount`` to the work done and show it (for work finished piece by piece, e.g. the
        tasks of a plan spread over several sweeps sharing one line)."""
        self.update(self.done + amount)

    def update(self, done: float, *, steps: int | None = None, particles: int = 0, extra: str = "") -> None:
        """Show ``done`` out of the total; ``steps`` taken so far and the ``particles`` they move
        give the rates (omitted when ``steps`` is None); ``extra`` is appended."""
        self.done = done
        if not self.enabled:
            return
        el = time.perf_counter() - self.start
        frac = min(1.0, done / self.total) if self.total > 0 else 1.0
        todo = self.total - self.start_at
        here = min(1.0, (done - self.start_at) / todo) if todo > 0 else 1.0  # fraction of this process's work
        eta = el * (1 - here) / here if here > 0 else float("inf")
        line = f"{self.label} = {done:.1f} / {self.total:.1f} ({100 * frac:4.1f}%)"
        if steps is not None:
            sps = steps / el if el > 0 else 0.0
            line += f" | {sps:8.0f} steps/s | {sps * particles:.2e} particle-steps/s"
        line += (f" | {extra}" if extra else "") + f" | ETA {_fmt_duration(eta) if eta != float('inf') else '?'}"
        pad = max(0, self._last_len - len(line))
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()
        self._last_len = len(line)

    def close(self, summary: str = "") -> None:
        """End the line and print ``summary`` (if any)."""
        if self.enabled and self._last_len:
            self.stream.write("\n")
        if summary:
            self.stream.write(summary + "\n")
        self.stream.flush()
