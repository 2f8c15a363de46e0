"""Ctrl-C and SIGTERM held off while compiled code runs: one rule for every numba kernel and CHOLMOD call.

Python raises KeyboardInterrupt (and the CLI's SIGTERM handler its ``Terminated``) at the next bytecode
the main thread runs. Inside a call into compiled code that bytecode can be a Python callback the C side
does not expect to fail: a numba dispatcher's argument typing and cache loading, scikit-sparse's CHOLMOD
error handler. An exception raised there leaves the call half done (a numba dispatcher's call corrupted, a
CHOLMOD factor freed while still referenced), and the process can die later with SIGSEGV (``finray snap``
under Ctrl-C: exit 139, intermittent, as the signal had to land in that window).

:class:`deferred_signals` closes the window: while it is active, SIGINT and SIGTERM are recorded instead
of handled; when the compiled call returns, the first one recorded is handed to the handler it would
have met (Python's: KeyboardInterrupt; the CLI's: ``Terminated``). Main thread only, and only over
Python-level handlers (SIG_DFL and SIG_IGN keep their meaning); nested uses defer to the outermost.
"""

from __future__ import annotations

import signal
import threading

__all__ = ["deferred_signals"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class deferred_signals:  # noqa: N801 - used as a context manager, like contextlib's
    """``with deferred_signals() as held:`` SIGINT and SIGTERM recorded in ``held.hit`` (the signal number)
    and delivered at the end of the block (see the module). ``held.hit`` can be polled inside the block to
    stop a long computation between compiled calls."""

    _active = None  # the outermost instance in force (main thread)

    def __init__(self):
        self.hit = None
        self._old = {}

    def __enter__(self):
        self.hit = None
        self._old = {}
        if deferred_signals._active is not None or threading.current_thread() is not threading.main_thread():
            return deferred_signals._active or self
        for sig in _SIGNALS:
            handler = signal.getsignal(sig)
            if callable(handler):
                self._old[sig] = signal.signal(sig, self._record)
        deferred_signals._active = self
        return self

    def _record(self, signum, frame):
        if self.hit is None:
            self.hit = signum

    def __exit__(self, kind, exc, tb):
        if deferred_signals._active is not self:
            return False
        deferred_signals._active = None
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        if self.hit is not None and kind is None:
            handler = self._old.get(self.hit)
            if callable(handler):
                handler(self.hit, None)  # Python's SIGINT handler raises KeyboardInterrupt here
        return False
