"""Progress of a long batch: a tqdm bar on a terminal, and on anything else
(a log file, CI) one plain line every so often instead of a bar's
carriage-return redraws."""

from __future__ import annotations

import sys
import time


class Progress:
    """Counts finished items out of `total` (`initial` already done).

    On a terminal it is a tqdm bar; otherwise it prints ``<unit>s: done/total
    (percent), rate/s, about N min left`` to `stream` at most every
    `interval` seconds, and once at the end. Use as a context manager.
    """

    def __init__(
        self,
        total: int,
        *,
        initial: int = 0,
        unit: str = "episode",
        stream=None,
        interval: float = 30.0,
    ):
        self._total = int(total)
        self._done = int(initial)
        self._start_done = int(initial)
        self._unit = unit
        self._stream = stream if stream is not None else sys.stderr
        self._interval = float(interval)
        self._bar = None
        self._start = time.monotonic()
        self._last = self._start
        isatty = getattr(self._stream, "isatty", None)
        if isatty is not None and isatty():
            from tqdm import tqdm

            self._bar = tqdm(
                total=self._total,
                initial=self._done,
                unit=unit,
                smoothing=0.05,
                file=self._stream,
            )

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self._done > self._start_done:
            self._print()

    def update(self, count: int = 1) -> None:
        self._done += count
        if self._bar is not None:
            self._bar.update(count)
            return
        now = time.monotonic()
        if now - self._last >= self._interval:
            self._last = now
            self._print()

    def line(self) -> str:
        """The status line printed off a terminal."""
        elapsed = time.monotonic() - self._start
        ran = self._done - self._start_done
        rate = ran / elapsed if elapsed > 0 else 0.0
        percent = 100.0 * self._done / self._total if self._total else 100.0
        text = (
            f"{self._unit}s: {self._done}/{self._total} ({percent:.0f} %), {rate:.2f}/s"
        )
        left = self._total - self._done
        if left > 0 and rate > 0:
            text += f", about {left / rate / 60:.1f} min left"
        return text

    def _print(self) -> None:
        print(self.line(), file=self._stream, flush=True)
