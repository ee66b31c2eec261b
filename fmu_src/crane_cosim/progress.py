"""Progress of a long command on stderr: a bar on a terminal, a line per tenth in a log.

A tqdm bar redraws itself with carriage returns: on a terminal that is one line, in a
file or a CI log it is hundreds.  :func:`progress` gives the bar only when the stream
is a terminal; redirected, it writes one plain line each time another tenth of the
work is done (``chart: 40 % (17 of 42 points)``).  Either stays silent for work that
ends within ``delay`` seconds, and entirely with ``enabled=False``.  The object
returned has tqdm's ``update``, ``close``, ``total`` and ``n`` and is a context manager.
"""
from __future__ import annotations

import sys
import time

__all__ = ["progress", "TenthLines"]


class TenthLines:
    """``desc: 30 % (3 of 10 cases)``: one line per tenth of ``total``, after ``delay`` s."""

    def __init__(self, total: int, desc: str, unit: str = "step", stream=None, delay: float = 1.0):
        self.total, self.desc, self.unit, self.n = max(int(total), 0), desc, unit, 0
        self.stream = stream if stream is not None else sys.stderr
        self.delay = delay
        self._start = time.monotonic()
        self._tenths = 0

    def update(self, n: int = 1) -> None:
        self.n += n
        if self.total <= 0:
            return
        tenths = min(10, 10 * self.n // self.total)
        if tenths > self._tenths and time.monotonic() - self._start >= self.delay:
            units = self.unit if self.total == 1 else self.unit + "s"
            print(f"{self.desc}: {10 * tenths} % ({min(self.n, self.total)} of {self.total} {units})",
                  file=self.stream, flush=True)
        self._tenths = max(self._tenths, tenths)

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):        # no isatty, or closed
        return False


def progress(total: int, desc: str, unit: str = "step", enabled: bool = True, stream=None,
             delay: float = 1.0):
    """A progress reporter for ``total`` units of work (see the module docstring)."""
    stream = stream if stream is not None else sys.stderr
    if enabled and _is_terminal(stream):
        from tqdm import tqdm
        return tqdm(total=total, desc=desc, unit=unit, delay=delay, file=stream, leave=False)
    reporter = TenthLines(total, desc, unit, stream, delay)
    if not enabled:
        reporter.total = 0                       # counts, never prints
    return reporter
