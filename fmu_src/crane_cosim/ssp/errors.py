"""Errors raised for malformed or unsupported SSP packages."""


class SSPError(ValueError):
    """A malformed, inconsistent or unsupported SSP package.

    The message is a single line that names the offending element
    (component, connector, connection or parameter), so that a command line
    can print it as ``error: <message>``.
    """


class SimulationInterrupted(KeyboardInterrupt):
    """The user interrupted a run; the CSV written so far is complete.

    Attributes
    ----------
    time : float
        Time of the last row written.
    rows : int
        Number of rows written to the CSV file.
    output : str or None
        Path of the CSV file, if any.
    """

    def __init__(self, time, rows, output):
        super().__init__(f"interrupted at t={time:g} s; {rows} complete rows in {output}")
        self.time = time
        self.rows = rows
        self.output = output
