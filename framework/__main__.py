"""``python -m emsbench``: the same command line as the ``emsbench`` script."""

from emsbench.cli import entry

if __name__ == "__main__":
    entry()
