"""``python -m crane_cosim.ssp run FILE.ssp [options]``.

Ends as the ``truck-crane`` command does (crane_cosim.console): through
``pythonfmu_compat.exit_process``, not the interpreter's teardown, which pythonfmu
0.7.0's binaries can abort ("corrupted double-linked list") once they were loaded."""

from crane_fmi.pythonfmu_compat import exit_process

from .command_line import main_ssp

exit_process(int(main_ssp() or 0))
