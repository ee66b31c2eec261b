"""Entry point of the ``truck-crane`` command.

- A Ctrl-C while the (heavy) imports run ends with one line and exit status 130, as
  it does during a run.
- The process ends with ``os._exit`` after Python's own exit handlers
  (:func:`crane_fmi.pythonfmu_compat.exit_process` says which pythonfmu 0.7.0
  behaviour that answers).
"""
import sys

from crane_fmi.pythonfmu_compat import exit_process


def run() -> int:
    """Import and run the command line; the exit status."""
    try:
        from .cli import main as cli_main
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:      # the installed ad16.toml is damaged (read at import)
        if type(exc).__name__ != "ParameterTableError":
            raise
        print(f"error: {exc}; reinstall truck-crane-fmu (pip install) or restore the file", file=sys.stderr)
        return 1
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
    exit_process(int(status or 0))
