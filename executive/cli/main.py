"""The ``toolsmith`` command line: one table of command groups, each adding its own commands.

Every group module (:data:`COMMAND_GROUPS`) adds its parsers and sets ``handler`` on each with
``set_defaults``; :func:`main` parses, calls the handler and turns bad input into one line on
stderr with exit code 2. The groups import heavy libraries inside their handlers, so parsing and
``--help`` import no planner search code, no simulator and no learning library.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool

from toolsmith.executive.cli import bench, perception, plan, replay, report, run, suite, world
from toolsmith.executive.cli.options import (
    CONFIG_NAMES,
    HEURISTIC_NAMES,
    SEARCH_NAMES,
    Handler,
    RawDefaultsFormatter,
    Subcommands,
)
from toolsmith.executive.cli.signals import StopSignals
from toolsmith.worlds.numerics import pin_blas_kernels

__all__ = ["CONFIG_NAMES", "HEURISTIC_NAMES", "SEARCH_NAMES", "build_parser", "main"]

DESCRIPTION = """\
toolsmith: a robot executive that improvises missing tools with Feature Guided Search (FGS).

Exit codes: 0 success, 1 the task could not be done (no plan, no construction left),
2 bad input (the message names the file, line or field), 130 interrupted (Ctrl-C),
143 stopped by SIGTERM (129 SIGHUP), 141 the output was closed (a pipe to head).
A stop signal is a Ctrl-C in every command: what was computed is kept (results files are saved
after every case), traces end with complete: false."""

COMMAND_GROUPS: tuple[Callable[[Subcommands], None], ...] = (
    plan.register,
    bench.register,
    world.register,
    perception.register,
    replay.register,
    report.register,
    run.register,
    suite.register,
)
"""Each group's ``register(commands)``, in the order of the help's command list."""

EXIT_NOT_DONE = 1
"""The task or the run could not be done (also: a worker process died mid-case)."""
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
"""128 + SIGINT: the shell's code for a command stopped by Ctrl-C."""
EXIT_BROKEN_PIPE = 141
"""128 + SIGPIPE: what a command killed by a closed pipe exits with, so ``pipefail`` sees it."""


def _version() -> str:
    """Return ``toolsmith <version>``."""
    import toolsmith

    return f"toolsmith {toolsmith.__version__}"


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every ``toolsmith`` command, built from :data:`COMMAND_GROUPS`."""
    parser = argparse.ArgumentParser(
        prog="toolsmith", description=DESCRIPTION, formatter_class=RawDefaultsFormatter
    )
    parser.add_argument("--version", action="version", version=_version())
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for register in COMMAND_GROUPS:
        register(commands)
    return parser


def _input_errors() -> tuple[type[Exception], ...]:
    """Return the exception classes that mean bad input: each package's error base."""
    from toolsmith.executive.errors import ExecutiveError
    from toolsmith.manipulation.errors import ManipulationError
    from toolsmith.perception.errors import PerceptionError
    from toolsmith.planner.errors import PlannerError
    from toolsmith.worlds.errors import ScenarioError

    return (PlannerError, ScenarioError, ManipulationError, PerceptionError, ExecutiveError)


def dispatch(args: argparse.Namespace) -> int:
    """Call the command's handler; bad input becomes one line on stderr and exit code 2.

    Args:
        args: Parsed arguments with the ``handler`` their command set.

    Returns:
        The handler's exit code, 2 on bad input, 130 on Ctrl-C, 143 on SIGTERM, 129 on SIGHUP
        (every handler runs inside :class:`StopSignals`, so a stop signal is a Ctrl-C).
    """
    handler: Handler = args.handler
    errors = _input_errors()
    stop = StopSignals()
    try:
        with stop:
            return handler(args)
    except errors as exc:
        print(f"toolsmith: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenProcessPool:
        # A worker killed from outside (out of memory, a signal to it alone) or crashed: the
        # sweeps save after every case, so what finished is kept; the rest did not run.
        print(
            "toolsmith: error: a worker process died before its case finished (killed from "
            "outside or out of memory); the cases finished so far are kept in --out",
            file=sys.stderr,
        )
        return EXIT_NOT_DONE
    except RecursionError:
        # A last net: the JSON readers name the file; this is one nested deeper than Python goes.
        print("toolsmith: error: an input is nested too deeply to read", file=sys.stderr)
        return EXIT_BAD_INPUT
    except UnicodeDecodeError as exc:
        # A last net: every reader goes through worlds.files, which names the file.
        print(
            f"toolsmith: error: not UTF-8 text at byte offset {exc.start}: {exc}", file=sys.stderr
        )
        return EXIT_BAD_INPUT
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):
            raise
        # A last net for a file the command did not check first: one line, never a traceback.
        from toolsmith.worlds.files import reason

        where = f"{exc.filename}: " if exc.filename else ""
        print(f"toolsmith: error: {where}{reason(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        if stop.received is not None:
            print(f"toolsmith: stopped by {stop.received.name}", file=sys.stderr)
            return stop.exit_code()
        print("toolsmith: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def import_simulator_quietly() -> None:
    """Import pybullet with stderr on the null device, so its build-time banner is not printed.

    pybullet prints ``pybullet build time: ...`` on stderr when first imported; a command's
    stderr should hold only its progress and its one-line error. Commands that never touch the
    simulator (``plan``) set ``simulator=False`` and skip the import.
    """
    if "pybullet" in sys.modules:
        return
    try:
        sys.stderr.flush()
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        fd = -1  # not a real file (a test's capture): the banner goes to the process's fd 2
    target = fd if fd >= 0 else 2
    saved = os.dup(target)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, target)
        import pybullet  # noqa: F401  (imported for its side effect: the banner, silenced)
    finally:
        os.dup2(saved, target)
        os.close(saved)
        os.close(devnull)


def _quiet_stdout() -> None:
    """Point stdout at the null device, so that the interpreter's last flush fails no more."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return  # not a real file (a test's capture): nothing left to flush
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``toolsmith`` command line and return its exit code.

    Args:
        argv: The arguments after the program name; default ``sys.argv[1:]``.

    Returns:
        The exit code: 0 success, 1 task not done, 2 bad input, 130 Ctrl-C, 141 closed output,
        128 + the signal for a run stopped by SIGTERM or SIGHUP.
    """
    # The process set-up, once, before anything imports numpy (see worlds.numerics).
    pin_blas_kernels()
    args = build_parser().parse_args(argv)
    if getattr(args, "simulator", True):
        import_simulator_quietly()
    try:
        code = dispatch(args)
        if sys.stdout is not None:  # None: started with stdout closed (``>&-``)
            sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    return code


if __name__ == "__main__":
    sys.exit(main())
