"""SIGTERM and SIGHUP handled as Ctrl-C is, in every command.

``timeout``, a container stop and a CI cancellation send SIGTERM; a closed terminal sends SIGHUP.
:func:`toolsmith.executive.cli.main.dispatch` runs every handler inside :class:`StopSignals`, so
either signal becomes the :class:`KeyboardInterrupt` that a command already answers by braking the
motion and keeping what it has (results files are saved after every case, traces are closed with
``complete: false``), and the command exits 128 + the signal: 143 for SIGTERM, 129 for SIGHUP.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType

STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
"""Signals that stop a command smoothly, as Ctrl-C does."""


class StopSignals:
    """While entered, SIGTERM and SIGHUP do what Ctrl-C does now, and the signal is kept.

    The handler passes the signal on to the SIGINT handler in force when it arrives: during a
    run that is the runner's smooth stop (or the interactive operator's abort request), before
    and after it Python's, which raises :class:`KeyboardInterrupt`. Only the main thread can
    set handlers; elsewhere this does nothing.

    Attributes:
        received: The last stop signal received, or None.
    """

    def __init__(self) -> None:
        self.received: signal.Signals | None = None
        self._previous: dict[signal.Signals, object] = {}

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        """Keep the signal and interrupt as Ctrl-C would, naming the signal to the handler."""
        self.received = signal.Signals(signum)
        interrupt = signal.getsignal(signal.SIGINT)
        if not callable(interrupt):  # SIGINT ignored or default: stop as Python's Ctrl-C does
            raise KeyboardInterrupt
        interrupt(signum, frame)

    def exit_code(self) -> int:
        """Return 128 + the received signal, the shell's code for a command it stopped."""
        return 128 + int(self.received) if self.received is not None else 130
