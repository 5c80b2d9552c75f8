"""SIGINT, SIGTERM and SIGHUP ask a process to stop cleanly."""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
from collections.abc import Callable
from typing import Any

from nad.services.runtime.log import kv

STOP_SIGNALS = tuple(
    s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s
)


def install_stop_signals(
    stop: Callable[[], None], is_stopping: Callable[[], bool], log: logging.Logger
) -> Callable[[], None]:
    """Call ``stop`` on the first stop signal; returns a function restoring the previous handlers.

    A repeated signal (a second Ctrl-C, or the one the kernel sends per exiting thread of a dead
    parent) is logged and ignored: it must not cut cleanup short. Outside the main thread
    (where Python allows no handlers) nothing is installed."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}

    def on_signal(signum, _frame):
        name = signal.Signals(signum).name
        if is_stopping():
            log.info("already stopping; finishing cleanly", extra=kv(signal=name))
            return
        log.info("stopping", extra=kv(signal=name))
        stop()

    for s in previous:
        signal.signal(s, on_signal)

    def restore() -> None:
        for s, h in previous.items():
            signal.signal(s, h)

    return restore


def close_session(session: Any, restore_signals: Callable[[], None] | None) -> None:
    """The end of an owner's bus session (a node's or a composite's): ``session`` closed (None:
    not this owner's to close; an error while closing at exit is no news) and the previous stop
    signal handlers restored (``restore_signals``, from :func:`install_stop_signals`)."""
    if session is not None:
        with contextlib.suppress(Exception):
            session.close()
    if restore_signals is not None:
        restore_signals()
