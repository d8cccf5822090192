"""The one interrupt mechanism: SIGINT and SIGTERM become a flag that the run loops check
between chunks (a KeyboardInterrupt raised inside a compiled kernel or an exudyn callback
would surface as a SystemError and lose the run)."""
from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager

HANDLED = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """Set by a handled signal; ``bool(request)`` says whether to stop."""

    def __init__(self):
        self.signal_name = None

    def __bool__(self):
        return self.signal_name is not None

    raise_now = False       # inside abandonable(): the work is dropped at once

    def set(self, signum, _frame=None):
        self.signal_name = signal.Signals(signum).name
        if self.raise_now:
            raise_interrupt(signum, _frame)

    @property
    def exit_code(self) -> int:
        """128 + the signal's number, the shell's convention (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + int(getattr(signal, self.signal_name or "SIGINT"))


_active: list[StopRequest] = []


# Python called back from C through ctypes drops any exception it raises ("Exception ignored on
# calling ctypes callback function"): llvmlite's, inside numba's compile, and the compile then fails
# ("no compiled object yet"), a traceback from exudyn's load user function instead of the interrupt
CTYPES_CALLBACK_PACKAGES = ("llvmlite",)


def _in_finalizer(frame) -> bool:
    """Whether the signal landed where a raised exception is printed as ignored and dropped: an
    object's ``__del__``, or a ctypes callback of CTYPES_CALLBACK_PACKAGES (the innermost frame's file)."""
    code = frame.f_code if frame is not None else None
    if code is not None and any(f"{os.sep}{name}{os.sep}" in code.co_filename for name in CTYPES_CALLBACK_PACKAGES):
        return True
    while frame is not None:
        if frame.f_code.co_name == "__del__":
            return True
        frame = frame.f_back
    return False


def raise_interrupt(signum, frame):
    """Raise KeyboardInterrupt(signal name) where the signal landed (a handler's body). Inside a
    finalizer (a ``__del__``, e.g. a progress bar's) or a ctypes callback (llvmlite's, while numba
    compiles) Python would print the exception as ignored, with its traceback, and drop it; the same
    signal is then sent again 20 ms later, to land outside it."""
    if _in_finalizer(frame):
        _send_again(signum)
        return
    _watch_dropped()
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _send_again(signum):
    again = threading.Timer(0.02, os.kill, (os.getpid(), signum))
    again.daemon = True
    again.start()


def _watch_dropped():
    """Python drops the exception of other callbacks too: a weakref's (numba's typing context keeps
    one per global it compiles against), printed "Exception ignored in" with a traceback. A
    KeyboardInterrupt of raise_interrupt that reaches sys.unraisablehook is sent again instead, as from
    a finalizer; any other exception goes to the hook in place before."""
    previous = sys.unraisablehook
    if getattr(previous, "sends_interrupts_again", False):
        return

    def hook(unraisable):
        exc = unraisable.exc_value
        if isinstance(exc, KeyboardInterrupt) and exc.args and exc.args[0] in {s.name for s in HANDLED}:
            _send_again(signal.Signals[exc.args[0]])
        else:
            previous(unraisable)
    setattr(hook, "sends_interrupts_again", True)     # a mark: installed once per process
    sys.unraisablehook = hook


@contextmanager
def stop_requests():
    """Within the block, SIGINT and SIGTERM set the yielded :class:`StopRequest` instead of
    raising. Nested blocks share the outermost request. Off the main thread (where signals
    cannot be handled) the request stays unset."""
    if _active:
        yield _active[-1]
        return
    request = StopRequest()
    old = {}
    if threading.current_thread() is threading.main_thread():
        for sig in HANDLED:
            old[sig] = signal.signal(sig, request.set)
    _active.append(request)
    try:
        yield request
    finally:
        _active.pop()
        for sig, handler in old.items():
            signal.signal(sig, handler)


@contextmanager
def abandonable():
    """Within the block (work that can be dropped: building tables before the integration),
    a handled signal raises KeyboardInterrupt at once instead of waiting for a flag check.
    Outside any :func:`stop_requests` block, Python's own SIGINT handling applies anyway."""
    if not _active:
        yield
        return
    request = _active[-1]
    if request:
        raise KeyboardInterrupt(request.signal_name)
    previous, request.raise_now = request.raise_now, True
    try:
        yield
    finally:
        request.raise_now = previous
