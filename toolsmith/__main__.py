"""``python -m toolsmith``: the same as the ``toolsmith`` command."""

from __future__ import annotations

import sys

from toolsmith.executive.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
