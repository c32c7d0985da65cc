"""Symmetries of the closed loop, checked on whole simulated trajectories.

* relabelling agents permutes the trajectory (any field);
* quadratic field: a common translation, and a common rotation of positions *and* headings, map
  trajectories onto each other (X = -2 (x, y) and H = -2 I are equivariant);
* a mirror-symmetric initial condition (x -> -x, theta -> pi - theta) stays symmetric.

Agreement is up to integration error: both runs use rtol = 1e-10 and are compared at ATOL.
"""
from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from flexflock_ref import Scenario, simulate

ATOL = 1e-6  # both runs at rtol 1e-10 over t_end = 4: observed differences are ~1e-9
RUN = {"t_end": 4.0, "samples": 9, "rtol": 1e-10, "atol": 1e-12}


def _scenario(x, y, th, field="quadratic", policy="asp", graph="complete", edges=None):
    g = {"kind": graph} if edges is None else {"kind": "edges", "edges": [list(e) for e in edges]}
    return Scenario.from_dict({
        "model": {"field": field, "policy": policy, "potential": "quadratic", "d_nom": 2.0, "lambda": 1.0},
        "graph": g, "initial": {"x": list(x), "y": list(y), "theta": list(th)}, "run": RUN})


def _spread(x, y, min_sep=0.3):
    P = np.stack([x, y], 1)
    D = np.linalg.norm(P[:, None] - P[None], axis=-1) + np.eye(len(x)) * 10
    return D.min() > min_sep


coords = st.floats(-2.0, 2.0, allow_nan=False)
angles = st.floats(-math.pi, math.pi, allow_nan=False)


@given(data=st.data(), field=st.sampled_from(["quadratic", "cubic"]))
def test_relabelling_permutes_trajectory(data, field):
    n = 4
    x = np.array(data.draw(st.lists(coords, min_size=n, max_size=n)))
    y = np.array(data.draw(st.lists(st.floats(0.5, 2.0), min_size=n, max_size=n)))
    th = np.array(data.draw(st.lists(angles, min_size=n, max_size=n)))
    assume(_spread(x, y))
    perm = np.array(data.draw(st.permutations(range(n))))
    edges = [(0, 1), (1, 2), (2, 3), (0, 2)]
    inv = np.argsort(perm)  # new agent k is old agent perm[k]; old agent i is new agent inv[i]
    a = simulate(_scenario(x, y, th, field, edges=edges))
    b = simulate(_scenario(x[perm], y[perm], th[perm], field, edges=[(int(inv[i]), int(inv[j])) for i, j in edges]))
    for key in ("x", "y", "theta"):
        np.testing.assert_allclose(getattr(b, key), getattr(a, key)[:, perm], atol=ATOL)
    np.testing.assert_allclose(b.V, a.V, rtol=1e-8, atol=ATOL)


@given(x=st.lists(coords, min_size=4, max_size=4), y=st.lists(coords, min_size=4, max_size=4),
       th=st.lists(angles, min_size=4, max_size=4), shift=st.tuples(coords, coords), phi=angles)
def test_quadratic_field_translation_and_rotation(x, y, th, shift, phi):
    x, y, th = map(np.array, (x, y, th))
    assume(_spread(x, y))
    base = simulate(_scenario(x, y, th))
    moved = simulate(_scenario(x + shift[0], y + shift[1], th))
    np.testing.assert_allclose(moved.x - shift[0], base.x, atol=ATOL)
    np.testing.assert_allclose(moved.y - shift[1], base.y, atol=ATOL)
    np.testing.assert_allclose(moved.theta, base.theta, atol=ATOL)
    c, s = math.cos(phi), math.sin(phi)
    rot = simulate(_scenario(c * x - s * y, s * x + c * y, th + phi))
    np.testing.assert_allclose(rot.x, c * base.x - s * base.y, atol=ATOL)
    np.testing.assert_allclose(rot.y, s * base.x + c * base.y, atol=ATOL)
    np.testing.assert_allclose(rot.theta - phi, base.theta, atol=ATOL)
    np.testing.assert_allclose(rot.mu, base.mu, atol=ATOL)


@given(half=st.lists(st.tuples(st.floats(0.5, 2.0), st.floats(0.5, 2.0), angles), min_size=2, max_size=2),
       field=st.sampled_from(["quadratic", "cubic"]))
def test_mirror_symmetric_initial_condition_stays_symmetric(half, field):
    # agents 0, 1 on the right; 2, 3 their mirror images across x = 0 (both fields are even in x).
    # The 4-cycle 0-1-2-3 is mirror invariant and has no edge between an agent and its own image: with
    # such an edge the symmetric motion can be strongly unstable (mirror pairs meeting at x = 0 amplify
    # rounding by ~e^{30 t}), a property of the flow, not of the code.
    x = np.array([h[0] for h in half] + [-h[0] for h in half])
    y = np.array([h[1] for h in half] * 2)
    th = np.array([h[2] for h in half] + [math.pi - h[2] for h in half])
    assume(_spread(x, y))
    tr = simulate(_scenario(x, y, th, field, edges=[(0, 1), (1, 2), (2, 3), (0, 3)]))
    np.testing.assert_allclose(tr.x[:, 2:], -tr.x[:, :2], atol=ATOL)
    np.testing.assert_allclose(tr.y[:, 2:], tr.y[:, :2], atol=ATOL)
    dth = (tr.theta[:, 2:] - (math.pi - tr.theta[:, :2]) + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(dth, 0.0, atol=ATOL)
