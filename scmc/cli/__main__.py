"""``python -m scmc.cli``: the same as the ``scmc-fab`` command (the package's import
already holds SIGINT and SIGTERM from its first statement, see ``scmc.cli``)."""

import sys

from . import main

sys.exit(main())
