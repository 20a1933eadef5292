"""``python -m emsbench``: the same command line as the ``emsbench`` script."""

import sys

from emsbench.cli import main

if __name__ == "__main__":
    sys.exit(main())
