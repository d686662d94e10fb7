"""Ctrl-C, told apart from failures.

The truth model runs Python callbacks inside Exudyn's solver, and Exudyn turns an exception
raised there (the ``KeyboardInterrupt`` of a Ctrl-C) into a solver failure. :func:`watch`
records that SIGINT arrived, so that the command line reports an interrupt as an interrupt
(exit 130) and a dataset does not record a stopped run as failed.
"""
from __future__ import annotations

import contextlib
import signal
import threading

_requested = False


def requested() -> bool:
    """True once SIGINT arrived while :func:`watch` was active."""
    return _requested


def _handler(signum, frame):
    global _requested
    _requested = True
    raise KeyboardInterrupt


@contextlib.contextmanager
def watch():
    """Record SIGINT (and still raise ``KeyboardInterrupt``) while the block runs."""
    global _requested
    _requested = False
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        # not the main thread, or SIGINT ignored (a background job) or handled by the caller
        yield
        return
    previous = signal.signal(signal.SIGINT, _handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def reraise() -> None:
    """Raise ``KeyboardInterrupt`` if SIGINT arrived: call it where a failure may be the
    solver's report of an interrupt."""
    if _requested:
        raise KeyboardInterrupt


def _terminate(signum, frame):
    global _requested
    _requested = True
    raise KeyboardInterrupt(f"signal {signum}")


@contextlib.contextmanager
def sigterm_stops():
    """While the block runs, SIGTERM (a batch system, ``kill``) stops like Ctrl-C: the block's
    cleanup runs (workers ended, partial output removed)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
