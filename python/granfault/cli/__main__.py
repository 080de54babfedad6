"""``python -m granfault.cli``: the ``granfault`` command without the console script."""

import sys

from granfault.cli.main import main

__all__: list[str] = []

sys.exit(main())
