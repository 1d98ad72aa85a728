"""Shared setup of the executive tests.

pytest runs in rootdir/prepend mode without ``__init__.py`` files, so a conftest puts its own
folder on ``sys.path``: this one makes ``run_doubles`` (the world and service doubles beside it)
importable from the subfolders too (``tests/executive/behaviours/``).
"""

from __future__ import annotations
