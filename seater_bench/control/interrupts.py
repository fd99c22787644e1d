"""Ctrl-C inside a CasADi solve reaches the command. CasADi's IPOPT interface catches the
KeyboardInterrupt that Python's SIGINT handler raises in its callback and returns
`NonIpopt_Exception_Thrown`, so a closed loop would take it for a failed solve and go on, and
Ctrl-C would be lost. count_interrupts() (the command line installs it) counts every SIGINT as it
raises; raise_if_interrupted(before), after a solve, raises the KeyboardInterrupt the solve
swallowed."""

from __future__ import annotations

import signal
from types import FrameType

_count = 0


def interrupt(signum: int, frame: FrameType | None) -> None:
    """A signal handler: count the signal and raise KeyboardInterrupt (for SIGINT, and for
    SIGTERM where a command stops on it as on Ctrl-C)."""
    global _count
    _count += 1
    raise KeyboardInterrupt


def count_interrupts() -> None:
    """Count SIGINT in this process, where it raises KeyboardInterrupt as Python's own handler
    does; a process that handles SIGINT otherwise (a worker ignores it) is left alone."""
    try:
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            signal.signal(signal.SIGINT, interrupt)
    except ValueError:  # not the main thread
        pass


def interrupts() -> int:
    """How many SIGINTs this process has had (since count_interrupts)."""
    return _count


def raise_if_interrupted(before: int) -> None:
    """KeyboardInterrupt if a SIGINT came since interrupts() said `before`."""
    if _count != before:
        raise KeyboardInterrupt
