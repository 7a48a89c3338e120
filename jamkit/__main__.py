"""``python -m jamkit``: the same command line as the ``jamkit`` script."""

import sys

from .cli import main

sys.exit(main())
