"""``python -m sins``: the same command line as the ``sins`` console script."""

import sys

from sins.cli import main

sys.exit(main())
