"""Ctrl-C and SIGTERM where resources are acquired and where C extensions run: held while a block acquires what
it must release (`deferred`), told apart from a failure when an extension wrapped them (`interrupted`), and
SIGTERM remembered (`terminate`), so that one whose exception an extension lost (raised inside a callback that
ignores exceptions: llvmlite's, while numba compiles) still ends the run at its next step (`check`) and is
reported as SIGTERM whatever error follows (`terminated`)."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import NoReturn

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_terminated = False  # SIGTERM came (in this process, since `reset`); a plain flag: no lock in a handler


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, as Ctrl-C is: every `finally` runs, so a bus log is flushed and
    closed and a guest or a worker pool is stopped."""


def terminate() -> NoReturn:
    """SIGTERM's handler's part: remember it, and raise Terminated where the program is."""
    global _terminated
    _terminated = True
    raise Terminated


def terminated() -> bool:
    return _terminated


def reset() -> None:
    """A command's start (`hil.cli.main.main`, which may run several times in one process)."""
    global _terminated
    _terminated = False


def check() -> None:
    """At a step's end: a SIGTERM whose exception was lost raised again, here where nothing swallows it."""
    if _terminated:
        raise Terminated


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Ctrl-C and SIGTERM held while the block acquires what it must release (a pool's processes, a run's buses
    and log), then delivered to this process's own handlers, where a `finally` or an exit stack around the block
    releases it: nothing half acquired is left behind. A process started in the block starts with both blocked
    (a thread's mask is inherited), so the terminal's Ctrl-C, sent to the whole process group, reaches only this
    process, which stops it (`hil.batch.executor._init_worker` unblocks SIGTERM). In a thread other than the
    main one (which signals never interrupt) it holds nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    handlers = {sig: signal.signal(sig, lambda signum, frame: caught.append(signum)) for sig in STOP_SIGNALS}
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        for sig in dict.fromkeys(caught):
            signal.raise_signal(sig)


def interrupted(exc: BaseException) -> bool:
    """Ctrl-C or SIGTERM that a C extension (numba's dispatcher, pickle) wrapped: its handler's exception raised
    inside the extension, which returned anyway, so CPython raised SystemError from it. Not a failure to retry
    or to swallow: the interruption, to pass on."""
    return isinstance(exc, SystemError) and isinstance(exc.__cause__, KeyboardInterrupt)
