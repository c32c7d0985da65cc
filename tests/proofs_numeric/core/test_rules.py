"""The one convergence / drift rule on synthetic trajectories (it must be able to say each outcome)."""
from types import SimpleNamespace

import numpy as np

from flexflock_base.settings import manifest
from proofs_numeric.core.profiles import PROFILES, profile_named
from proofs_numeric.core.rules import CONVERGENCE, assess_drift


def _traj(e_of_t, d_of_t, s_end=2.0):
    t = np.linspace(0.0, 90.0, 91)
    e = np.array([[e_of_t(x), 0.0] for x in t])
    d = np.array([[d_of_t(x), 2.0] for x in t])
    return SimpleNamespace(t=t, e=e, d=d, s=np.full_like(e, s_end), active=np.ones_like(e, bool),
                           edges=np.array([[0, 1], [1, 2]]))


def test_steady_drift_with_e_bounded_away_is_non_convergent():
    e0 = 0.3
    a = assess_drift(_traj(lambda t: e0, lambda t: 2.0 + np.tanh(e0 / 2) * t), 30.0)
    assert a.status == "non_convergent" and a.bounded_away and a.steady_drift


def test_decaying_error_is_slow_and_a_small_one_is_converged():
    slow = assess_drift(_traj(lambda t: 0.5 * np.exp(-t / 20), lambda t: 2.0 + 0.1 * t), 30.0)
    assert slow.status == "slow" and not slow.bounded_away
    done = assess_drift(_traj(lambda t: 1e-4, lambda t: 2.0), 30.0)
    assert done.status == "converged" and done.max_abs_e_at_end < CONVERGENCE.conv_tol


def test_drift_that_does_not_match_the_mechanism_is_slow():
    # e bounded away but d not moving at tanh(e/2): not the saturation mechanism
    a = assess_drift(_traj(lambda t: 0.3, lambda t: 2.0), 30.0)
    assert a.status == "slow" and a.bounded_away and not a.steady_drift


def test_profiles_are_objects_decoded_once_and_recorded():
    assert profile_named("quick") is PROFILES["quick"] and profile_named("full") is PROFILES["full"]
    d = PROFILES["quick"].to_dict()
    assert d["sampling"]["pointwise_states"] == 40 and d["campaigns"]["reps"] == 3
    assert set(manifest()["rules"]) == {"convergence", "drift", "replay", "settling"}
