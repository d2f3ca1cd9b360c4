"""``python -m fabrication.cli``: the same as the ``scmc-fab`` command."""

import sys

from . import main

sys.exit(main())
