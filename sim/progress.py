"""Progress of a long run on stderr: done / total, rate, elapsed and ETA.

``Progress(total, unit, label)``; ``update(done, note="")`` as work gets done; ``close()``.
On a terminal one line is redrawn in place (at most 5 times a second); anywhere else (a
pipe, a log file, CI) a whole line is written and flushed at most every ``every_s``
wall seconds (default 10 s), so a reader sees progress as it happens. The ETA is the
remaining work at the rate of the last window (a run whose phases go at different
speeds, like the SITL's tethered and latched phases, gets the current phase's rate),
shown as ``ETA ~…``. The total may change while running (``set_total``): the SITL's
end is an event, its total the current estimate. Every line also goes to the
``bolas.progress`` logger at DEBUG (the run's log file).
"""

from __future__ import annotations

import logging
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import IO

log = logging.getLogger("bolas.progress")


def _clock(seconds: float) -> str:
    s = max(0, round(seconds))
    if s >= 3600:
        return f"{s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


class Progress:
    """See the module docstring. ``enabled=False``: nothing is written."""

    def __init__(
        self,
        total: float,
        unit: str = "",
        label: str = "",
        enabled: bool = True,
        stream: IO[str] | None = None,
        every_s: float = 10.0,
        clock: Callable[[], float] | None = None,
    ) -> None:
        self.total = float(total)
        self.unit = unit
        self.label = label
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = 0.2 if self.tty else every_s
        self._now = clock or time.perf_counter
        self.t0 = self._now()
        self._last = -1e9
        self._window: deque[tuple[float, float]] = deque(maxlen=30)
        self.done = 0.0
        self.lines = 0

    def set_total(self, total: float) -> None:
        """A new estimate of the total."""
        self.total = max(float(total), self.done)

    def eta_s(self) -> float | None:
        """Wall seconds left at the recent rate (None before two samples)."""
        if len(self._window) < 2:
            return None
        (w0, d0), (w1, d1) = self._window[0], self._window[-1]
        if d1 <= d0 or w1 <= w0:
            return None
        return (self.total - self.done) * (w1 - w0) / (d1 - d0)

    def line(self, note: str = "") -> str:
        """The progress line now."""
        frac = self.done / self.total if self.total > 0 else 0.0
        eta = self.eta_s()
        parts = [
            f"{self.label} {100.0 * frac:5.1f} %",
            f"{self.done:.6g}/{self.total:.6g} {self.unit}".rstrip(),
            f"elapsed {_clock(self._now() - self.t0)}",
            "ETA ~" + (_clock(eta) if eta is not None else "?"),
        ]
        return "  ".join(parts) + (f"  {note}" if note else "")

    def update(self, done: float, note: str = "") -> None:
        """``done`` units finished so far; writes a line when one is due."""
        self.done = float(done)
        now = self._now()
        self._window.append((now, self.done))
        if not self.enabled or now - self._last < self.every_s:
            return
        self._last = now
        self.write(self.line(note))

    def write(self, text: str) -> None:
        """Write ``text`` as the progress line."""
        log.debug(text)
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r\x1b[2K" + text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self.lines += 1

    def message(self, text: str) -> None:
        """A message line that must not be overwritten (clears a terminal's progress line
        first); logged at INFO."""
        if self.enabled and self.tty:
            self.stream.write("\r\x1b[2K")
            self.stream.flush()
        logging.getLogger("bolas").info(text)

    def close(self, note: str = "done") -> None:
        """The final line."""
        if self.enabled:
            self._last = -1e9
            self.write(self.line(note))
            if self.tty:
                self.stream.write("\n")
                self.stream.flush()
