"""The fixed-grid drive loop of every FMU run: time grid, inputs, recorder, loop.

FMPy's design (``fmpy.simulation``: an ``Input`` applied before each step, a
``Recorder`` sampled after it), with the objects' state their own:

- :class:`TimeGrid`: :math:`t_k = t_0 + k h`, :math:`k = 0 \\dots n`; time is never
  accumulated, and every step is handed the same :math:`h`;
- :class:`SignalInputs`: input functions of time set on an :class:`FmuSession`
  before each step;
- :class:`Recorder`: one row (time first) after initialization and after each step,
  handed to a sink (a CSV writer) as it is recorded;
- :func:`drive`: the loop.  A system is anything with ``step(time, step_size)``: an
  :class:`~crane_cosim.fmu_session.FmuSession` or an SSP master/engine.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["TimeGrid", "GridError", "SignalInputs", "Recorder", "drive", "FmuRunError", "stopped_early"]

#: most communication steps of one run (every row is kept in memory)
MAX_STEPS = 10_000_000


class GridError(ValueError):
    """A start, stop and step that make no grid: one-line message."""


class FmuRunError(RuntimeError):
    """An FMU run that did not reach its stop time (the message is the FMU's own).

    ``messages``: the FMU's error messages (its first is quoted in the message).
    """

    def __init__(self, message, messages=()):
        super().__init__(message)
        self.messages = list(messages)

    def __reduce__(self):       # picklable with its messages (dask workers)
        return (type(self), (str(self), self.messages))


def stopped_early(what, refused, grid) -> FmuRunError:
    """:class:`FmuRunError` for a run of ``what`` over ``grid`` that ``refused``
    (:class:`~crane_cosim.fmu_session.FmuRefused`: a step, or the initialization at
    the grid's start) before its stop time."""
    at = refused.time if refused.time is not None else grid.start
    cause = refused.fmu_message or "no message from the FMU"
    return FmuRunError(f"{what} stopped at t = {at:g} s of {grid.stop:g} s: {cause}", refused.messages)


@dataclass(frozen=True)
class TimeGrid:
    """``steps`` communication steps of ``step`` seconds from ``start``."""

    start: float
    step: float
    steps: int

    def time(self, k: int) -> float:
        return self.start + k * self.step

    @property
    def stop(self) -> float:
        return self.time(self.steps)

    @classmethod
    def spanning(cls, start, stop, step) -> "TimeGrid":
        """The grid from ``start`` to ``stop``; :class:`GridError` unless ``stop - start``
        is a whole number (at most :data:`MAX_STEPS`) of ``step``."""
        if not (step and step > 0 and math.isfinite(step)):
            raise GridError(f"step size {step!r} must be positive and finite")
        if stop is None or not math.isfinite(stop) or stop <= start:
            raise GridError(f"stop time {stop!r} must be finite and greater than the start time {start!r}")
        ratio = (stop - start) / step
        if ratio > MAX_STEPS:
            raise GridError(f"{ratio:.3g} steps of {step!r} s to {stop!r} s; at most {MAX_STEPS:.0e}")
        steps = round(ratio)
        if abs(ratio - steps) > 1e-9 * max(1.0, ratio):
            raise GridError(f"stop time {stop!r} is not start time {start!r} plus a whole number "
                            f"of steps of {step!r}")
        return cls(float(start), float(step), int(steps))


class SignalInputs:
    """Inputs of ``session`` as functions of time (a constant is held), set by :meth:`apply`.

    Parameters
    ----------
    session : FmuSession
    signals : dict
        Variable name -> callable ``f(t)`` or a number.
    """

    def __init__(self, session, signals: dict):
        self._functions = [f if callable(f) else (lambda t, c=float(f): c) for f in signals.values()]
        self._write = session.writer(list(signals))

    def apply(self, time: float) -> None:
        self._write([f(time) for f in self._functions])


class Recorder:
    """Rows ``(time, *read())`` sampled by :func:`drive`.

    Parameters
    ----------
    read : callable
        Returns the recorded values (a sequence, in the columns' order after time).
    dtype : numpy dtype
        Of :meth:`result`: ``time`` and one field per value.
    sink : callable, optional
        Called with each row as it is recorded (a CSV writer's ``write``).
    """

    def __init__(self, read, dtype, sink=None):
        self._read, self.dtype, self.sink = read, np.dtype(dtype), sink
        self.rows = []

    def sample(self, time: float) -> None:
        row = (time, *self._read())
        if self.sink is not None:
            self.sink(row)
        self.rows.append(row)

    def result(self) -> np.ndarray:
        return np.array(self.rows, dtype=self.dtype)


def drive(system, grid: TimeGrid, recorder, inputs=None, interrupt=None, progress=None, until=None) -> int:
    """Run ``system`` (initialized) over ``grid``; returns the number of steps taken.

    The row at ``grid.start`` is recorded first; then for each step: Ctrl-C
    (``interrupt.check()``, between two steps), ``inputs.apply(t_k)``,
    ``system.step(t_k, h)``, ``recorder.sample(t_k+1)``, ``progress.update(1)``;
    ``until()`` true ends the run early.  A refused step raises from
    ``system.step`` (:class:`~crane_cosim.fmu_session.FmuRefused` for a session),
    after every row before it was recorded.
    """
    recorder.sample(grid.start)
    for k in range(grid.steps):
        if interrupt is not None:
            interrupt.check()
        time = grid.time(k)
        if inputs is not None:
            inputs.apply(time)
        system.step(time, grid.step)
        recorder.sample(grid.time(k + 1))
        if progress is not None:
            progress.update(1)
        if until is not None and until():
            return k + 1
    return grid.steps
