"""``python -m nnsample``: the command line of :mod:`nnsample.cli`."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
