"""Command line: ``python -m crane_report [--short] [--out docs]``."""
from __future__ import annotations

import argparse
import sys
import time

from .report import build


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m crane_report",
                                 description="Write the validation report (validation.md, figures, "
                                             "parameters.md) from the current model code.")
    ap.add_argument("--short", action="store_true",
                    help="reduced version for CI: short runs, fewer points; same key numbers")
    ap.add_argument("--out", default="docs", help="output folder (default: docs)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    numbers = build(args.out, short=args.short, log=lambda s: print(s, file=sys.stderr, flush=True))
    print(f"wrote {args.out}/validation.md ({'short' if args.short else 'full'}) "
          f"in {time.perf_counter() - t0:.0f} s; {len(numbers)} sections", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
