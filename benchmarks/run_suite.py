"""Thin script around ``hybridplan bench`` (same arguments), for checkouts without the CLI wired in.

    PYTHONPATH=. python benchmarks/run_suite.py --scenarios builtins --methods pso,rrtstar --seeds 5 --out bench-out
"""

import sys

from hybridplan.bench.cli import standalone_main

if __name__ == "__main__":
    sys.exit(standalone_main())
