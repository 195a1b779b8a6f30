"""Signals: SIGTERM stops a command as Ctrl-C does."""

from __future__ import annotations

import signal

__all__ = ["raise_keyboard_interrupt"]


def raise_keyboard_interrupt(signum: int, frame: object) -> None:
    """A SIGTERM handler: stop as Ctrl-C does (``finally`` blocks run, a forced run puts back the run
    it replaces, and the command says how to resume)."""
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")
