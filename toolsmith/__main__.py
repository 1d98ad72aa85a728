"""``python -m toolsmith``: the same as the ``toolsmith`` command.

One difference from the installed script needs undoing here. When a stop signal or Ctrl-C raises
``KeyboardInterrupt`` while Python is executing code from a string (a dataclass being created
during an import, say), CPython marks the interrupt as unhandled even though the command catches
it; under ``-m`` the interpreter then ends itself with SIGINT after a clean exit, so SIGTERM's
143 would read as 130. After such a stop the exit functions run here and the process exits with
the command's own code.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import sys

from toolsmith.executive.cli.main import main

STOPPED_CODES = frozenset({129, 130, 143})
"""Exit codes of a command stopped by SIGHUP, Ctrl-C or SIGTERM."""


def exit_after_stop(code: int) -> None:
    """Run the exit functions, flush the output and exit with ``code`` at once.

    Args:
        code: The command's exit code.
    """
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe: nothing left to say
            stream.flush()
    os._exit(code)


if __name__ == "__main__":
    code = main()
    if code in STOPPED_CODES:
        exit_after_stop(code)
    sys.exit(code)
