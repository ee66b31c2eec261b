"""The external engines (Ecos, libcosim) run in a child process.

Both are C++ libraries that load every FMU of the package into the process that
calls them; an FMU or a model description they cannot handle can crash them
(Ecos segfaults on the Reference-FMUs' Feedthrough.fmu), which in this process
would end the run without a word and lose the result the caller holds.  So
:class:`EngineProcess` starts a Python child (``python -c``, not
``multiprocessing``, so a caller's script is never imported again), which opens
the package, builds :class:`~crane_cosim.ssp.ecos_engine.EcosEngine` or
:class:`~crane_cosim.ssp.libcosim_engine.LibcosimEngine` and answers
``initialize``/``step``/``close`` requests over a socket pair with the recorded
row. Messages are JSON (numbers round-trip exactly, NaN included): what comes back
from a process that runs others' FMUs is parsed, never unpickled.  This process keeps the loop, the recorder and the CSV writer
(:mod:`crane_cosim.drive`, :mod:`crane_cosim.results_csv`), so every row the
engine delivered is written whatever becomes of the child.

* An error the engine raises (an ``SSPError``, an FMU's refusal as
  RuntimeError, ...) is raised here as it was raised there: same type (of
  :data:`ERROR_TYPES`; any other as RuntimeError naming it), same message, same
  exit status.
* A child that dies (a signal, or an exit without an answer) raises
  :class:`EngineCrashed`: one line naming the engine, the signal and what it was
  doing.
* The child runs in its own session and ignores SIGINT: Ctrl-C is this
  process's (between steps, as for every run); closing ends the child, a child
  that does not end within :data:`CLOSE_TIMEOUT` seconds is killed, and one
  whose parent is gone ends at its next request.

POSIX only (the socket is handed over as an inherited file descriptor); on
Windows the engines run in this process as before.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import traceback
from multiprocessing.connection import Connection

from .errors import SSPError


ENGINE_NAMES = {"ecos": "Ecos", "libcosim": "libcosim"}
CLOSE_TIMEOUT = 30.0
"""Seconds a child may take to close its engine and exit before it is killed."""
SUPPORTED = os.name == "posix"

_BOOTSTRAP = ("import json, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
              "from multiprocessing.connection import Connection; "
              "channel = Connection(int(sys.argv[1])); sys.path[:] = json.loads(channel.recv_bytes()); "
              "from crane_cosim.ssp.engine_process import serve; serve(channel)")
#: the error types that cross from the child as themselves (their message is their one argument)
ERROR_TYPES = {cls.__name__: cls for cls in (SSPError, RuntimeError, ValueError, OSError)}


class EngineCrashed(RuntimeError):
    """The engine's child process died instead of answering (a signal, or an exit)."""


def _signal_name(number):
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


def _send(channel, message):
    channel.send_bytes(json.dumps(message).encode())


def _receive(channel):
    return json.loads(channel.recv_bytes().decode())


def _error_message(error) -> dict:
    """What the child sends for an engine's error."""
    name = type(error).__name__
    if ERROR_TYPES.get(name) is type(error):
        return {"type": name, "message": str(error)}
    return {"type": "RuntimeError", "message": f"{name}: {error}"}


def _error(answer) -> Exception:
    """The parent's exception for the child's error message (parsed, checked)."""
    if not isinstance(answer, dict) or not isinstance(answer.get("message"), str):
        return RuntimeError(f"unreadable error from the engine's process: {answer!r:.200}")
    return ERROR_TYPES.get(answer.get("type"), RuntimeError)(answer["message"])


class EngineProcess:
    """An :class:`EcosEngine` or :class:`LibcosimEngine` in a child process (same interface).

    Parameters
    ----------
    engine : {'ecos', 'libcosim'}
    package : path-like
        The ``.ssp`` archive or directory as the user gave it (libcosim reads it as written).
    directory : path-like
        The unpacked package (this process's extraction of an archive), which the child reads.
    variant, parameter_set : str or None
        As given to :func:`~crane_cosim.ssp.runner.run_ssp`.
    recorded : sequence of str
        ``'Component.variable'`` columns, in the order of the rows.
    step_size : float
    """

    def __init__(self, engine, package, directory, variant, parameter_set, recorded, step_size):
        self.name = ENGINE_NAMES[engine]
        self.recorded = list(recorded)
        self._row = None
        self._process = None
        self.closing_error = None
        ours, theirs = socket.socketpair()
        try:
            # its own session: a terminal's Ctrl-C reaches this process only, even while
            # the child starts (before it ignores SIGINT)
            self._process = subprocess.Popen([sys.executable, "-c", _BOOTSTRAP, str(theirs.fileno())],
                                             pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL,
                                             start_new_session=True)
        finally:
            theirs.close()
        self._channel = Connection(ours.detach())
        try:
            _send(self._channel, list(sys.path))
            self._call("loading the package", "open", engine, str(package), str(directory), variant,
                       parameter_set, self.recorded, step_size)
        except BaseException:
            self.close()
            raise

    def _wait(self, process):
        """The child's exit status, after at most :data:`CLOSE_TIMEOUT` seconds (then it is killed)."""
        try:
            return process.wait(timeout=CLOSE_TIMEOUT)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            return None

    def _crashed(self, what, status):
        if status is None:
            how = f"did not end within {CLOSE_TIMEOUT:g} s and was killed"
        elif status < 0:
            how = f"was killed by {_signal_name(-status)} (signal {-status})"
        else:
            how = f"exited with status {status} without an answer"
        return EngineCrashed(f"the {self.name} engine crashed while {what}: its process {how}")

    def _died(self, what):
        """The error for a child that stopped answering while ``what`` (it is reaped)."""
        process, self._process = self._process, None
        self._channel.close()
        return self._crashed(what, self._wait(process))

    def _call(self, what, *request):
        """Send ``request``; the answer's value, or raise the engine's error or :class:`EngineCrashed`."""
        try:
            _send(self._channel, list(request))
            kind, value = _receive(self._channel)
        except (EOFError, OSError, ValueError):     # ValueError: not JSON, or not a pair
            raise self._died(what) from None
        if kind == "error":
            raise _error(value)
        return value

    def initialize(self, start_time, stop_time):
        """The engine's initialization; the recorded row at the start time follows."""
        self._row = self._call("initializing the system", "initialize", start_time, stop_time)

    def step(self, time, step_size):
        """One macro step from ``time``."""
        self._row = self._call(f"stepping from t={time:g} s", "step", time, step_size)

    def read_recorded(self):
        """The row the engine read after the last initialization or step."""
        return dict(zip(self.recorded, self._row))

    def close(self):
        """Close the engine and end the child; a crash while closing is kept in :attr:`closing_error`."""
        process, self._process = self._process, None
        if process is None:            # never started, or already reaped after a crash
            return
        try:
            if not self._channel.closed:
                try:
                    _send(self._channel, ["close"])
                    kind, value = _receive(self._channel)
                    if kind == "error":
                        self.closing_error = _error(value)
                except (EOFError, OSError, ValueError):    # it had ended (after refusing to open)
                    pass
                self._channel.close()
            status = self._wait(process)
            if status != 0 and self.closing_error is None:
                self.closing_error = self._crashed("closing", status)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()


def _open(engine, package, directory, variant, parameter_set, recorded, step_size):
    from .ssd_reader import read_system_structure
    from .validation import plan_system

    structure = read_system_structure(directory, variant, source_folder=False)
    plan = plan_system(structure, parameter_set)
    if engine == "ecos":
        from .ecos_engine import EcosEngine
        return EcosEngine(plan, recorded, step_size)
    from .libcosim_engine import LibcosimEngine
    return LibcosimEngine(plan, recorded, step_size, package)


def serve(channel):
    """The child's side: open the engine, answer requests until ``close``, then exit."""
    from crane_fmi.pythonfmu_compat import exit_process

    engine = recorded = None
    status = 0
    try:
        while True:
            try:
                request = _receive(channel)
            except (EOFError, OSError):         # the parent is gone
                break
            kind, arguments = request[0], request[1:]
            try:
                value = None
                if kind == "open":
                    recorded = arguments[5]
                    engine = _open(*arguments)
                elif kind == "close":
                    engine, closing = None, engine
                    if closing is not None:
                        closing.close()
                else:
                    getattr(engine, kind)(*arguments)
                    row = engine.read_recorded()
                    value = [row[name] for name in recorded]
                answer = ("ok", value)
            except Exception as error:
                answer = ("error", _error_message(error))
            try:
                _send(channel, answer)
            except OSError:                     # the parent is gone
                break
            if kind == "close" or (kind == "open" and answer[0] == "error"):
                break
    except BaseException:
        traceback.print_exc()
        status = 1
    finally:
        if engine is not None:
            try:
                engine.close()
            except Exception:
                status = 1
        # pythonfmu 0.7.0's binaries can abort the interpreter's teardown once loaded
        exit_process(status)
