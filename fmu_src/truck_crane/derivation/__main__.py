"""``python -m truck_crane.derivation``: every generated file, in dependency order:
the equations (sympy, ~10 s), the C parameter table (from data/ad16.toml and the
kernels' P_NAMES) and the layout headers (from truck_crane/layout.py and signals.py)."""
from . import build, layout_headers, params_table

build.main()
params_table.main()
layout_headers.main()
