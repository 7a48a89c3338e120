"""``python -m jamkit.cli``: the same command line as the ``jamkit`` script."""

import sys

from . import main

sys.exit(main())
