"""``python -m hybridplan.bench ...``: the ``bench`` subcommand on its own."""

import sys

from .cli import standalone_main

if __name__ == "__main__":
    sys.exit(standalone_main())
