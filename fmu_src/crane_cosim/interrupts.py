"""Ctrl-C taken between steps: a SIGINT sets a flag that the run loop checks.

An interrupt raised inside an FMU call (pythonfmu runs the slave's Python code in
this interpreter) would become fmi2Fatal there, and one raised while a CSV line is
written would leave half a row; so while a run is on, SIGINT only sets a flag and
:meth:`DeferredInterrupt.check` raises :class:`KeyboardInterrupt` at a safe point.
"""
from __future__ import annotations

import signal
import threading


class DeferredInterrupt:
    """Context manager: SIGINT is deferred to :meth:`check` (main thread only)."""

    def __init__(self):
        self.pending = False
        self._previous = None

    def _handler(self, signum, frame):
        self.pending = True

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def check(self) -> None:
        """Raise KeyboardInterrupt if Ctrl-C was pressed since entering."""
        if self.pending:
            raise KeyboardInterrupt

    def __exit__(self, exc_type, exc, tb):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
        if self.pending and exc_type is None:
            raise KeyboardInterrupt
        return False
