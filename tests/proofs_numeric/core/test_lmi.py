"""Lyapunov LMI certificates: certified only when the float64 re-check passes."""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from proofs_numeric.core.lmi import lyapunov_certificate


def _independent_check(A, cert):
    """Re-derive the certificate's claim without trusting its fields."""
    B = cert.basis
    As = B.T @ A @ B
    P = cert.P
    assert np.allclose(P, P.T)
    assert np.linalg.eigvalsh(P).min() > 0
    assert np.linalg.eigvalsh(As.T @ P + P @ As).max() < 0


def test_known_hurwitz_matrix_is_certified():
    A = np.array([[-1.0, 10.0, 0.0], [0.0, -2.0, 3.0], [0.0, 0.0, -0.5]])
    cert = lyapunov_certificate(A)
    assert cert.certified and not cert.restricted and cert.subspace_dim == 3
    _independent_check(A, cert)


def test_unstable_matrix_is_not_certified():
    A = np.array([[-1.0, 2.0], [0.0, 1e-3]])
    cert = lyapunov_certificate(A)
    assert not cert.certified
    assert "positive real part" in cert.reason


def test_degenerate_matrix_is_restricted_to_the_stable_subspace():
    # a free direction (zero eigenvalue), like a free heading of a resting agent
    A = np.array([[0.0, 1.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, -1.0]])
    cert = lyapunov_certificate(A)
    assert cert.certified and cert.restricted and cert.subspace_dim == 2 and len(cert.dropped) == 1
    _independent_check(A, cert)


def test_centre_only_matrix_is_not_certified():
    assert not lyapunov_certificate(np.array([[0.0, 1.0], [-1.0, 0.0]])).certified


def test_bad_input():
    with pytest.raises(ValueError):
        lyapunov_certificate(np.ones((2, 3)))
    with pytest.raises(ValueError):
        lyapunov_certificate(np.array([[np.nan]]))


@given(st.integers(2, 5), st.integers(0, 2**31 - 1))
def test_random_hurwitz_certified_and_planted_unstable_rejected(n, seed):
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((n, n))
    S = rng.standard_normal((n, n))
    A = -(M @ M.T + 0.1 * np.eye(n)) + (S - S.T)  # symmetric part negative definite: Hurwitz
    cert = lyapunov_certificate(A)
    assert cert.certified
    _independent_check(A, cert)
    T = rng.standard_normal((n, n)) + n * np.eye(n)
    D = np.diag(np.concatenate([[0.05], -rng.uniform(0.5, 2.0, n - 1)]))
    assert not lyapunov_certificate(T @ D @ np.linalg.inv(T)).certified
