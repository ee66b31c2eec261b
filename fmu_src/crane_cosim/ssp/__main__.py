"""``python -m crane_cosim.ssp run FILE.ssp [options]``."""

import sys

from .command_line import main_ssp

sys.exit(main_ssp())
