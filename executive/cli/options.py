"""What the commands share: the help formatter, parent parsers of shared options, value types.

Every command module adds its parsers with :func:`add_command`, so every ``--help`` shows every
default the same way; options that several commands take (``--out``, ``--jobs``, ``--seed``,
``--models``, ``--budget``) come from the parent parsers here, each command giving its own
metavar, default and words where they differ. Importing this module imports no project package
beyond the standard library.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

Handler = Callable[[argparse.Namespace], int]
"""A command's handler: the parsed arguments -> the exit code."""

Subcommands = argparse._SubParsersAction
"""What ``add_subparsers`` returns; commands are added to it."""

# The registries' names, spelled out so that starting the CLI imports no planner module;
# tests/executive/cli/test_cli_names.py checks them against the registries.
SEARCH_NAMES = ("astar", "wastar", "gbfs", "ehc", "ucs")
HEURISTIC_NAMES = ("blind", "hmax", "hadd", "ff", "lmcount", "lmcut")
CONFIG_NAMES = ("fs+h", "h", "fs", "ucs", "wastar+ff", "ehc+ff", "fs+lmcut")

RECOVERIES = 2
"""``--recoveries``'s default, spelled out as the registries' names are (the executive's
``executive.behaviours.base.RECOVERIES``; test_cli_names.py checks them)."""

RECOVERIES_HELP = (
    "times a plan is started again, the arm taking the handle another way, after an execution "
    "failure (no reach, a collision, no grip) before its pair counts as a failed attempt; 0 "
    "gives up on the first"
)
"""The words of ``--recoveries`` (bench sim, run)."""

PRIOR_JITTER_M = 0.02
"""``--prior-jitter``'s default, spelled out (``executive.behaviours.base.PRIOR_JITTER_M``)."""

PRIOR_JITTER_HELP = (
    "the robot is told each object's place up to M metres from the truth (seeded by the world; "
    "the camera's clusters are bound to the names by it), so that the binding is exercised; "
    "0 tells the true places; below the binding's 0.08 m gate"
)
"""The words of ``--prior-jitter`` (bench sim, run)."""

NO_MOVES_HELP = (
    "recoveries only take the handle another way: they move no object (an obstruction, a part "
    "out of reach, one lying in a prop's area)"
)
"""The words of ``--no-recovery-moves`` (bench sim, run)."""

MODELS_HELP = "trained perception models (default: perception/models, from toolsmith train)"
"""The words of ``--models``: its default is None, which means the shipped folder."""

BUDGET_HELP = (
    "stop a case after N >= 1 failed attempts; the first attempt always runs, so 0 is "
    "refused (default: no limit)"
)
"""The words of ``--budget`` (bench real, bench sim, run)."""


class DefaultsFormatter(argparse.HelpFormatter):
    """Append ``(default: X)`` to every option whose default is a value.

    A default of None, False (a flag) or a suppressed one says nothing by itself, so those
    options say in their own words what happens without them (``default: the scenario's``).
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if default is None or default is False or default is argparse.SUPPRESS:
            return text
        if isinstance(default, bool) or "%(default)" in text:
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            return f"{text} (default: %(default)s)"
        return text


class RawDefaultsFormatter(DefaultsFormatter, argparse.RawDescriptionHelpFormatter):
    """:class:`DefaultsFormatter` that keeps the description's line breaks (the top level)."""


def add_command(
    commands: Subcommands,
    name: str,
    *,
    help: str,
    description: str,
    epilog: str | None = None,
    parents: Sequence[argparse.ArgumentParser] = (),
) -> argparse.ArgumentParser:
    """Add one command with the shared formatter and return its parser.

    Args:
        commands: The subparsers to add to.
        name: The command's name.
        help: One line for the parent's command list.
        description: The command's ``--help`` text.
        epilog: An example, printed after the options.
        parents: Parent parsers of shared options.

    Returns:
        The new command's parser.
    """
    parser: argparse.ArgumentParser = commands.add_parser(
        name,
        help=help,
        description=description,
        epilog=epilog,
        parents=list(parents),
        formatter_class=DefaultsFormatter,
    )
    return parser


def _at_least(text: str, low: int) -> int:
    """Parse a whole number >= ``low``, or raise the argparse error that says so."""
    expected = f"expected a whole number >= {low}"
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{expected}, got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"{expected}, got {value}")
    return value


def count(text: str) -> int:
    """An argparse type: a whole number >= 1.

    Raises:
        argparse.ArgumentTypeError: Not a whole number, or below 1.
    """
    return _at_least(text, 1)


def whole(text: str) -> int:
    """An argparse type: a whole number >= 0.

    Raises:
        argparse.ArgumentTypeError: Not a whole number, or below 0.
    """
    return _at_least(text, 0)


def robustness_options() -> argparse.ArgumentParser:
    """Return a parent parser with the recoveries, the told jitter and the recovery moves."""
    parent = _parent()
    parent.add_argument("--recoveries", type=whole, default=RECOVERIES, metavar="N",
                        help=RECOVERIES_HELP)  # fmt: skip
    parent.add_argument("--prior-jitter", type=jitter, default=PRIOR_JITTER_M, metavar="M",
                        help=PRIOR_JITTER_HELP)  # fmt: skip
    parent.add_argument("--no-recovery-moves", action="store_true", help=NO_MOVES_HELP)
    return parent


def jitter(text: str) -> float:
    """An argparse type: metres in [0, 0.08), the told positions' jitter.

    Raises:
        argparse.ArgumentTypeError: Not a number, or outside [0, 0.08).
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected metres in [0, 0.08), got {text!r}") from None
    if not 0.0 <= value < 0.08:
        raise argparse.ArgumentTypeError(f"expected metres in [0, 0.08), got {value}")
    return value


def _parent() -> argparse.ArgumentParser:
    """Return an empty parent parser (no ``-h`` of its own)."""
    return argparse.ArgumentParser(add_help=False)


def out_option(
    metavar: str, help: str, *, required: bool = True, default: str | None = None
) -> argparse.ArgumentParser:
    """Return a parent parser with ``--out``: where a command writes.

    Args:
        metavar: What is written, for example ``FILE.json`` or ``DIR``.
        help: The option's words (a None default must be described here).
        required: Whether the command needs it.
        default: The path without ``--out`` (only when not required).

    Returns:
        The parent parser.
    """
    parent = _parent()
    parent.add_argument("--out", required=required, default=default, metavar=metavar, help=help)
    return parent


def jobs_option() -> argparse.ArgumentParser:
    """Return a parent parser with ``--jobs N``: worker processes, default 1, N >= 1 checked."""
    parent = _parent()
    parent.add_argument("--jobs", type=count, default=1, metavar="N", help="worker processes")
    return parent


def seed_option(default: int | None, help: str, metavar: str = "N") -> argparse.ArgumentParser:
    """Return a parent parser with ``--seed``.

    Args:
        default: The seed without ``--seed``; None means the command's own (say so in ``help``).
        help: The option's words.
        metavar: The value's name in the usage line.

    Returns:
        The parent parser.
    """
    parent = _parent()
    parent.add_argument("--seed", type=int, default=default, metavar=metavar, help=help)
    return parent


def models_option(help: str = MODELS_HELP) -> argparse.ArgumentParser:
    """Return a parent parser with ``--models DIR`` (default None: the shipped models)."""
    parent = _parent()
    parent.add_argument("--models", default=None, metavar="DIR", help=help)
    return parent


def budget_option(
    help: str = BUDGET_HELP,
    value_type: Callable[[str], int] = count,
) -> argparse.ArgumentParser:
    """Return a parent parser with ``--budget N`` (default None: no limit; N >= 1 checked).

    Args:
        help: The option's words.
        value_type: Parses and checks the value (:func:`count`: N >= 1).

    Returns:
        The parent parser.
    """
    parent = _parent()
    parent.add_argument("--budget", type=value_type, default=None, metavar="N", help=help)
    return parent


def seconds(text: str) -> float:
    """An argparse type: a positive, finite number of seconds.

    Raises:
        argparse.ArgumentTypeError: Not a number, not positive, or infinite.
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds > 0, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected seconds > 0, got {text}")
    return value


def config_names(text: str, extra: tuple[str, ...] = ()) -> tuple[str, ...]:
    """Split and check a comma-separated list of configuration names.

    Args:
        text: The option's value.
        extra: Names accepted besides the planner's configurations (``bench sim``'s baselines).

    Raises:
        PlannerError: No name, or a name that is no configuration (the valid ones listed).
    """
    from toolsmith.planner.benchmark import CONFIGS
    from toolsmith.planner.errors import PlannerError

    names = tuple(dict.fromkeys(part.strip() for part in text.split(",") if part.strip()))
    if not names:
        raise PlannerError("--config: give at least one configuration")
    known = (*CONFIGS, *extra)
    for name in names:
        if name not in known:
            raise PlannerError(f"unknown config {name!r} (known: {', '.join(known)})")
    return names
