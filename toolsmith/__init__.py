"""toolsmith: a robot executive that improvises missing tools with Feature Guided Search.

The packages live under this namespace: :mod:`toolsmith.planner`, :mod:`toolsmith.perception`,
:mod:`toolsmith.manipulation`, :mod:`toolsmith.worlds` and :mod:`toolsmith.executive`. Importing
any of them changes nothing in the process; the command line sets the process up.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("toolsmith")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
