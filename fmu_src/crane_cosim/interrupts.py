"""Ctrl-C taken between steps: a SIGINT sets a flag that the run loop checks.

An interrupt raised inside an FMU call (pythonfmu runs the slave's Python code in
this interpreter) would become fmi2Fatal there, and one raised while a CSV line is
written would leave half a row; so while a run is on, SIGINT only sets a flag and
:meth:`DeferredInterrupt.check` raises :class:`KeyboardInterrupt` at a safe point.
Every run of the package (CLI runs, sweeps, SSP runs) uses this one handler.
"""
from __future__ import annotations

import contextlib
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

    @contextlib.contextmanager
    def held(self):
        """SIGINT blocked while child processes start (a dask LocalCluster).

        The children inherit the blocked mask, so a terminal's Ctrl-C never reaches
        them (this process ends between cases and stops them); a Ctrl-C meanwhile
        stays pending until the block ends, when this handler takes it (ignoring it
        instead lost it).  Without signal masks (Windows) SIGINT is ignored meanwhile.
        """
        in_main = threading.current_thread() is threading.main_thread()
        mask = in_main and hasattr(signal, "pthread_sigmask")
        if mask:
            # started first: its start unblocks SIGINT in the calling thread again
            from multiprocessing import resource_tracker
            resource_tracker.ensure_running()
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        elif in_main:
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            yield self
        finally:
            if mask:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})   # a pending one lands now
            elif in_main:
                signal.signal(signal.SIGINT, previous)

    def __exit__(self, exc_type, exc, tb):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
        if self.pending and exc_type is None:
            raise KeyboardInterrupt
        return False
