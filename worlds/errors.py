"""Errors raised by the worlds package."""

from __future__ import annotations


class ScenarioError(Exception):
    """Bad world input: a malformed scenario, catalogue or data file (file and field named)."""


class FileAccessError(ScenarioError):
    """A file that cannot be read, decoded or written: the path and the reason are named.

    Raised by :mod:`toolsmith.worlds.files` for every package above ``worlds``, so that a bad
    encoding, a full disk or an unwritable ``--out`` is one line on the command line, exit 2.
    """
