"""Errors raised inside CVODES's callbacks come out of the CVODES call, never as a shorter run.

Python code runs inside a CasADi integration in two ways: CasADi's interrupt check, in every CVODES callback
(right-hand side, Jacobian set-up ``psetup``, ...), calls ``PyErr_CheckSignals``, which runs the Python signal
handlers there; and a ``casadi.Callback``'s ``eval``. CasADi catches what these raise, prints it on stderr
("psetup failed: KeyboardInterrupt") and hands CVODES an unrecoverable flag (``CV_RHSFUNC_FAIL``,
``CV_LSETUP_FAIL``, ...), which reaches Python as a RuntimeError like any integration that gave up. The
engines and the batch searches turn that RuntimeError into a failed run or a NaN column: a Ctrl-C (the default
handler raises KeyboardInterrupt) or a callback's error became a silently shorter trajectory.

:func:`native_call` is put around every CVODES call (:meth:`flexflock_ref.integrate.ClosedLoop.integrate`,
the batch searches, the oracle's one-step flow):

- in the main thread it wraps the Python handlers of SIGINT and SIGTERM so that what one raises is recorded,
  and raises that same exception (a KeyboardInterrupt stays one) when the call ends, however it ended;
- a :class:`GuardedCallback` records what its ``evaluate`` raises the same way (its type is kept);
- otherwise, a CVODES flag that only a C++ exception in a callback produces (:data:`EXCEPTION_FLAGS`; a
  right-hand side that fails numerically gives a recoverable flag instead) raises :class:`CallbackError`.

Any other RuntimeError (CVODES gave up: too much work, error-test or convergence failures, a singular Newton
matrix, which CasADi reports as ``CV_LSETUP_FAIL`` too) passes through unchanged: that is a run that failed.
Worker threads (Dask) receive no signals; their callbacks' errors are handled the same way.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

import casadi as ca

from flexflock_base.errors import FlexflockError

__all__ = ["EXCEPTION_FLAGS", "CallbackError", "GuardedCallback", "call", "native_call"]

#: CVODES return flags that CasADi produces only when a callback raised a C++ exception (a numerical failure of
#: the right-hand side is a recoverable flag: CV_REPTD_RHSFUNC_ERR, CV_FIRST_RHSFUNC_ERR)
EXCEPTION_FLAGS = ("CV_RHSFUNC_FAIL", "CV_RTFUNC_FAIL", "CV_QRHSFUNC_FAIL", "CV_SRHSFUNC_FAIL",
                   "CV_QSRHSFUNC_FAIL")
#: signals whose Python handlers are watched during a call
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_LOCAL = threading.local()  # .guards: the recording lists of the calls in progress in this thread


class CallbackError(FlexflockError):
    """A callback inside a CVODES integration raised (the run is not returned; the message says where)."""


def _guards() -> list:
    stack = getattr(_LOCAL, "guards", None)
    if stack is None:
        stack = _LOCAL.guards = []
    return stack


def _recording(handler, caught: list):
    def recorder(signum, frame):
        try:
            handler(signum, frame)
        except BaseException as exc:  # re-raised at the end of the call (CasADi swallows it here)
            caught.append(exc)
            raise
    return recorder


@contextmanager
def native_call(what: str = "CVODES"):
    """Around a CVODES call: an exception raised inside one of its callbacks is raised when the call ends.

    A call inside another (an engine's run wraps its calls) shares the outer one's recording and installs
    nothing: the signal handlers are swapped once per outermost call. ``what`` names the call in
    :class:`CallbackError`.
    """
    stack = _guards()
    own = not stack
    previous = {}
    if own:
        caught: list = []
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                h = signal.getsignal(s)
                if callable(h):
                    previous[s] = h
                    signal.signal(s, _recording(h, caught))
        stack.append(caught)
    else:
        caught = stack[-1]
    try:
        yield
    except RuntimeError as exc:
        if caught:
            raise caught[0] from None
        msg = str(exc)
        flag = next((f for f in EXCEPTION_FLAGS if f in msg), None)
        if flag is not None:
            raise CallbackError(f"{what}: a callback raised inside the integration ({flag}; CasADi printed "
                                "its message on stderr)") from exc
        raise
    except BaseException:
        if caught:
            raise caught[0] from None
        raise
    else:
        if caught:  # raised in a callback, and the call still returned
            raise caught[0] from None
    finally:
        if own:
            stack.pop()
            for s, h in previous.items():
                signal.signal(s, h)


def call(fn: ca.Function, *args, what: str = "CVODES", **kwargs):
    """``fn(*args, **kwargs)`` inside :func:`native_call`."""
    with native_call(what):
        return fn(*args, **kwargs)


class GuardedCallback(ca.Callback):
    """A ``casadi.Callback`` whose errors keep their type: subclasses implement :meth:`evaluate` (as ``eval``).

    What ``evaluate`` raises is recorded by the :func:`native_call` in progress and raised again when it ends.
    """

    def evaluate(self, arg: list) -> list:
        raise NotImplementedError

    def eval(self, arg):
        try:
            return self.evaluate(arg)
        except BaseException as exc:
            stack = _guards()
            if stack:
                stack[-1].append(exc)
            raise
