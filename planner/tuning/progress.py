"""Sweep progress on a text stream: runs done, rate and ETA."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TextIO


def _fmt_duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}h{m:02d}m" if h else (f"{m}m{sec:02d}s" if m else f"{sec}s")


class ProgressReporter:
    """Runs done, rate and ETA on ``stream``: one line updated in place on a TTY (at most
    ~10 times a second), otherwise a new line at every ~10 % and at the end."""

    def __init__(
        self,
        total: int,
        *,
        stream: TextIO | None,
        done: int = 0,
        label: str = "sweep",
        tty: bool | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = total
        self.done = done
        self.start_done = done
        self.stream = stream
        self.label = label
        isatty = getattr(stream, "isatty", None)
        self.tty = bool(tty if tty is not None else (callable(isatty) and isatty()))
        self.clock = clock
        self.t0 = clock()
        self._last_draw = -math.inf
        self._last_decile = self._decile()
        self._width = 0

    def _decile(self) -> int:
        return (10 * self.done) // self.total if self.total else 10

    def message(self, text: str) -> None:
        if self.stream is not None:
            self._clear()
            self.stream.write(text + "\n")
            self.stream.flush()

    def line(self) -> str:
        new = self.done - self.start_done
        elapsed = self.clock() - self.t0
        rate = new / elapsed if elapsed > 0 and new > 0 else 0.0
        left = self.total - self.done
        eta = left / rate if rate > 0 else (0.0 if left == 0 else math.inf)
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(round(20 * frac))
        return (
            f"{self.label} [{bar:<20}] {self.done}/{self.total} runs {100 * frac:3.0f}%  "
            f"{rate:.2f} runs/s  elapsed {_fmt_duration(elapsed)}  ETA {_fmt_duration(eta)}"
        )

    def _clear(self) -> None:
        if self.tty and self._width and self.stream is not None:
            self.stream.write("\r" + " " * self._width + "\r")
            self._width = 0

    def update(self, n: int = 1) -> None:
        self.done += n
        if self.stream is None:
            return
        now = self.clock()
        final = self.done >= self.total
        if self.tty:
            if final or now - self._last_draw >= 0.1:
                text = self.line()
                pad = max(0, self._width - len(text))
                self.stream.write("\r" + text + " " * pad)
                self.stream.flush()
                self._width = len(text)
                self._last_draw = now
        else:
            d = self._decile()
            if d > self._last_decile or final:
                self._last_decile = d
                self.stream.write(self.line() + "\n")
                self.stream.flush()

    def close(self) -> None:
        if self.stream is not None and self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0
