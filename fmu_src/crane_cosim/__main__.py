"""``python -m crane_cosim``: the truck-crane command line."""
from .cli import main

raise SystemExit(main())
