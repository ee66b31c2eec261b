"""``python -m crane_cosim``: the truck-crane command line."""
from .console import main

main()
