"""``python -m fabrication.cli``: the same as the ``scmc-fab`` command."""

import sys

from scmc.interrupts import Interrupted, handle_termination

handle_termination()   # before the remaining imports: an early Ctrl-C is one line, too
try:
    from . import main
except KeyboardInterrupt as exc:
    print("scmc-fab: interrupted", file=sys.stderr)
    sys.exit(exc.exit_code if isinstance(exc, Interrupted) else 130)

sys.exit(main())
