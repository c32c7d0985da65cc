"""An error raised inside a CVODES callback makes ``simulate`` raise; it never returns a shorter run.

A planted callback is added (as zeros) to the CVODES engine's right-hand side on the SX path, so that it runs
inside every right-hand side CVODES evaluates in a real switching run; it raises from its 30th evaluation.
Without :mod:`flexflock_ref.callbacks` each of these runs ends "failed" (the engine's RuntimeError path) or,
as the lead saw with a Ctrl-C, returns with fewer events than the reference.
"""
from __future__ import annotations

import os
import signal
import threading
import time

import casadi as ca
import numpy as np
import pytest

from flexflock_ref import simulate
from flexflock_ref.callbacks import CallbackError, GuardedCallback, native_call
from flexflock_ref.engines.cvodes import CvodesEngine
from flexflock_ref.families import lattice_scenario
from flexflock_ref.integrate import ClosedLoop, CvodesOptions

SX_PATH = CvodesEngine(CvodesOptions(native="off"))
RAISE_AT = 30


def _planted(base, action):
    """A callback of ``nz`` inputs returning zeros, doing ``action()`` at its RAISE_AT-th evaluation."""

    class Planted(base):
        def __init__(self, nz):
            base.__init__(self)
            self.nz, self.calls = nz, 0
            self.construct("planted", {"enable_fd": True})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(self.nz, 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(self.nz, 1)

        def _zeros(self, arg):
            self.calls += 1
            if self.calls == RAISE_AT:
                action()
            return [ca.DM.zeros(self.nz, 1)]

        evaluate = _zeros  # what GuardedCallback.eval calls
        if base is ca.Callback:
            eval = _zeros

    return Planted


@pytest.fixture
def plant(monkeypatch):
    """Install a planted callback in the closed loop's DAE (MX around the SX right-hand side)."""
    def install(base, action):
        made = []
        orig = ClosedLoop._dae

        def dae(self):
            d = orig(self)
            f = ca.Function("f", [d["x"], d["p"]], [d["ode"]])
            cb = _planted(base, action)(self.nz)
            made.append(cb)  # CasADi keeps a raw pointer: the Python object must stay alive
            x, p = ca.MX.sym("x", self.nz), ca.MX.sym("p", d["p"].numel())
            return {"x": x, "p": p, "ode": f(x, p) + cb(x)}

        monkeypatch.setattr(ClosedLoop, "_dae", dae)
        from flexflock_ref import integrate
        monkeypatch.setattr(integrate, "_LOOPS", {})  # no cached loop built without the plant
        return made
    return install


def _run(**overrides):
    return simulate(lattice_scenario(6, t_end=1.0).with_overrides(**overrides), engine=SX_PATH)


def _raise(exc):
    def action():
        raise exc
    return action


def test_the_plant_runs_inside_cvodes_and_changes_nothing(plant, monkeypatch):
    made = plant(GuardedCallback, lambda: None)
    tr = _run()
    assert tr.status == "ok" and made and made[0].calls > RAISE_AT  # the tests below are not vacuous
    monkeypatch.undo()  # the reference without the plant
    ref = _run()
    assert len(ref.events) == len(tr.events) > 0
    np.testing.assert_allclose(tr.final_state(), ref.final_state(), atol=1e-12)


@pytest.mark.parametrize("exc", [ValueError("planted"), KeyboardInterrupt()], ids=["ValueError", "KeyboardInterrupt"])
def test_a_guarded_callback_error_keeps_its_type(plant, exc):
    plant(GuardedCallback, _raise(exc))
    with pytest.raises(type(exc)):
        _run()


def test_a_plain_callback_error_is_a_callback_error(plant):
    """Adams (functional iteration): the callback runs in the right-hand side only, whose exception flag
    (CV_RHSFUNC_FAIL) only a C++ exception produces. (In BDF's Jacobian set-up a plain Callback's error is
    CV_LSETUP_FAIL, which a singular Newton matrix also gives: only a GuardedCallback is told apart there.)"""
    plant(ca.Callback, _raise(ValueError("planted")))
    with pytest.raises(CallbackError, match="CV_RHSFUNC_FAIL"):
        _run(method="adams")


@pytest.fixture
def default_sigint():
    """Python's own SIGINT handler for the test (a pytest-xdist worker runs with SIGINT ignored, and there a
    signal the test sends would be lost: the test would fail, or run on)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_a_sigint_inside_cvodes_is_a_keyboard_interrupt(plant, default_sigint):
    """A real SIGINT delivered while CVODES runs (the default handler raises inside CasADi's callback)."""
    plant(ca.Callback, lambda: os.kill(os.getpid(), signal.SIGINT))
    with pytest.raises(KeyboardInterrupt):
        _run()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handler is put back


def test_a_sigint_in_casadis_own_interrupt_check_is_a_keyboard_interrupt(default_sigint):
    """SIGINT from another thread during a long CVODES call without Python callbacks: CasADi's interrupt check
    runs the default handler inside CVODES (the lead's "psetup failed: KeyboardInterrupt")."""
    x, p = ca.SX.sym("x", 40), ca.SX.sym("p")
    ode = ca.vertcat(*[p * ca.sin(x[i - 1]) - x[i] ** 3 for i in range(40)])
    F = ca.integrator("long", "cvodes", {"x": x, "p": p, "ode": ode}, 0.0, [1.0],
                      {"disable_internal_warnings": True, "abstol": 1e-14, "reltol": 1e-14, "max_num_steps": 10 ** 8})
    timer = threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        deadline = time.monotonic() + 60.0  # a lost signal fails the test instead of running on
        with pytest.raises(KeyboardInterrupt):
            while time.monotonic() < deadline:  # each call about 0.05 s: the signal arrives inside one
                with native_call():
                    F(x0=np.ones(40), p=1e4)
    finally:
        timer.cancel()


def test_a_failed_integration_stays_a_runtime_error():
    """CVODES giving up (a finite-time blow-up) is not a callback error: a RuntimeError, as before."""
    x = ca.SX.sym("x")
    F = ca.integrator("blowup", "cvodes", {"x": x, "ode": x ** 2}, 0.0, [1.0],
                      {"disable_internal_warnings": True, "show_eval_warnings": False})
    with pytest.raises(RuntimeError) as info, native_call():
        F(x0=10.0)
    assert not isinstance(info.value, CallbackError)


@pytest.mark.parametrize("exc", [ValueError("planted"), KeyboardInterrupt()], ids=["ValueError", "KeyboardInterrupt"])
def test_the_compiled_engines_python_right_hand_side_raises_through(monkeypatch, exc):
    """Engine "compiled": scipy's stepper calls a Python right-hand side, and nothing on the way catches what
    it raises (ARKODE's C glue calls no Python at all: a signal's handler runs when the C call returns)."""
    from flexflock_ref.engines.table import ENGINE_TABLE
    from flexflock_ref.models import model_of
    from flexflock_ref.native.topology_kernels import TopologyKernels
    engine = ENGINE_TABLE["compiled"]
    ok, why = engine.available(model_of("quadratic", "asp", "quadratic"))
    if not ok:
        pytest.skip(why)
    orig, calls = TopologyKernels.bound_rhs, [0]

    def bound_rhs(self, *args):
        f = orig(self, *args)

        def planted(t, z):
            calls[0] += 1
            if calls[0] == RAISE_AT:
                raise exc
            return f(t, z)
        return planted

    monkeypatch.setattr(TopologyKernels, "bound_rhs", bound_rhs)
    with pytest.raises(type(exc)):
        simulate(lattice_scenario(6, t_end=1.0), engine=engine)
