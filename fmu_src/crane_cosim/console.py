"""Entry point of the ``truck-crane`` command.

- A Ctrl-C while the (heavy) imports run ends with one line and exit status 130, as
  it does during a run.
- The process ends with ``os._exit`` after Python's own exit handlers: pythonfmu
  0.7.0's library destructor (``finalizePythonInterpreter``) reads memory that the
  C++ static destructors already freed, which aborts some processes at exit
  ("corrupted double-linked list") after a run that succeeded.
"""
import atexit
import os
import sys


def _finish(status: int) -> None:
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)


def run() -> int:
    """Import and run the command line; the exit status."""
    try:
        from .cli import main as cli_main
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    try:
        return cli_main()
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def main() -> None:
    try:
        status = run()
    except SystemExit as exc:          # argparse: --help, usage errors
        status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        if exc.code is not None and not isinstance(exc.code, int):
            print(exc.code, file=sys.stderr)
    _finish(int(status or 0))
