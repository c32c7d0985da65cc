"""Local-stability certificates by a Lyapunov LMI, re-checked in float64.

For a Jacobian ``A`` we solve (cvxpy + Clarabel)

    A^T P + P A <= -eps I,     P >= I

and then re-check the returned ``P`` ourselves: symmetrise it, compute the eigenvalues of ``P`` and of
``Q = A^T P + P A`` with LAPACK, and call it *certified* only if ``P`` is positive definite and ``Q`` negative
definite with margins larger than a float64 rounding bound. The solver's word is never taken.

Degenerate directions (eigenvalues of A on the imaginary axis, e.g. free headings or symmetries of the
formation) make the plain LMI infeasible. We then restrict to the stable invariant subspace: an ordered
real Schur form ``A = Z T Z^T`` puts the eigenvalues with ``Re < -zero_tol`` first; with ``Z_s`` its first
``k`` columns, ``A_s = Z_s^T A Z_s`` is the restriction of A to that subspace and the LMI is solved for
``A_s``. The certificate then says so (``restricted=True``): it proves exponential decay of the component
in the stable subspace only, and nothing about the dropped directions. A matrix with an eigenvalue of
positive real part is never certified.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from flexflock_base.settings import settings_type


@settings_type("lmi")
@dataclass(frozen=True)
class LMIOptions:
    """Named tolerances of :func:`lyapunov_certificate`.

    Attributes
    ----------
    zero_tol : float
        Eigenvalues with ``|Re| <= zero_tol * max(1, ||A||)`` count as degenerate (dropped).
    round_factor : float
        The float64 re-check demands margins above ``round_factor * n * eps_machine * ||M||`` for each
        matrix M whose eigenvalues are checked (Weyl's bound on the LAPACK error, with a safety factor).
    """

    zero_tol: float = 1e-8
    round_factor: float = 100.0


@dataclass(frozen=True)
class LMICertificate:
    """Outcome of :func:`lyapunov_certificate`.

    Attributes
    ----------
    certified : bool
        True only after the float64 re-check passed.
    restricted : bool
        True when the LMI was solved on the stable invariant subspace (degenerate directions dropped).
    dim, subspace_dim : int
        Size of A and of the subspace the certificate is about.
    P : np.ndarray, shape (subspace_dim, subspace_dim)
        Symmetrised Lyapunov matrix (in the Schur basis when ``restricted``); empty when no solution.
    basis : np.ndarray, shape (dim, subspace_dim)
        Orthonormal basis of the certified subspace (identity when not restricted).
    eig_P_min, eig_Q_max : float
        Smallest eigenvalue of P, largest of Q = A_s^T P + P A_s (float64 re-check).
    residual : float
        ``max(0, eig_Q_max + eps, 1 - eig_P_min)``: how far the re-checked P misses the requested LMI.
    margin_P, margin_Q : float
        ``eig_P_min - bound_P`` and ``-eig_Q_max - bound_Q``: positive means the strict inequalities
        P > 0, Q < 0 survive the rounding bounds.
    eigenvalues : tuple of complex
        Eigenvalues of A; ``dropped`` lists the ones outside the certified subspace.
    solver_status : str
    reason : str
        Why not certified, or what the restriction means.
    """

    certified: bool
    restricted: bool
    dim: int
    subspace_dim: int
    P: np.ndarray = field(repr=False)
    basis: np.ndarray = field(repr=False)
    eig_P_min: float
    eig_Q_max: float
    residual: float
    margin_P: float
    margin_Q: float
    eigenvalues: tuple
    dropped: tuple
    solver_status: str
    reason: str
    eps: float

    def summary(self) -> dict:
        """JSON-friendly digest (no matrices)."""
        return {"certified": self.certified, "restricted": self.restricted, "dim": self.dim,
                "subspace_dim": self.subspace_dim, "eig_P_min": self.eig_P_min, "eig_Q_max": self.eig_Q_max,
                "residual": self.residual, "margin_P": self.margin_P, "margin_Q": self.margin_Q,
                "n_dropped": len(self.dropped), "max_re_eig": max((z.real for z in self.eigenvalues),
                                                                  default=float("nan")),
                "solver_status": self.solver_status, "reason": self.reason, "eps": self.eps}


def _stable_subspace(A: np.ndarray, thresh: float):
    """Orthonormal basis (dim, k) of the invariant subspace of eigenvalues with Re < -thresh."""
    _T, Z, k = sla.schur(A, output="real", sort=lambda re, im: re < -thresh)
    return Z[:, :k], k


def _recheck(As: np.ndarray, P: np.ndarray, eps: float, tol: LMIOptions):
    P = 0.5 * (P + P.T)
    Q = As.T @ P + P @ As
    Q = 0.5 * (Q + Q.T)
    n = P.shape[0]
    u = np.finfo(float).eps
    bound_P = tol.round_factor * n * u * np.linalg.norm(P, 2)
    # Q is formed in floating point: its own rounding error is O(n u ||A|| ||P||)
    bound_Q = tol.round_factor * n * u * (np.linalg.norm(Q, 2) + 2 * np.linalg.norm(As, 2) * np.linalg.norm(P, 2))
    eP = float(np.linalg.eigvalsh(P).min())
    eQ = float(np.linalg.eigvalsh(Q).max())
    return P, eP, eQ, float(eP - bound_P), float(-eQ - bound_Q)


def lyapunov_certificate(A, *, eps: float = 1e-6, tol: LMIOptions = LMIOptions()) -> LMICertificate:
    """Lyapunov certificate for x' = A x (restricted to the stable subspace when A is degenerate).

    Parameters
    ----------
    A : array_like, shape (n, n)
    eps : float
        Requested decay margin in ``A^T P + P A <= -eps I``.
    tol : LMIOptions

    Returns
    -------
    LMICertificate
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or not np.all(np.isfinite(A)):
        raise ValueError(f"A must be a finite square matrix, got shape {A.shape}")
    n = A.shape[0]
    eig = np.linalg.eigvals(A)
    scale = max(1.0, float(np.linalg.norm(A, 2)))
    thresh = tol.zero_tol * scale
    eig_t = tuple(complex(z) for z in eig)
    empty = np.zeros((0, 0))

    def fail(reason, k=0, basis=None, dropped=eig_t, status="not solved"):
        basis = np.zeros((n, 0)) if basis is None else basis
        return LMICertificate(False, k < n, n, k, empty, basis, float("nan"), float("nan"), float("inf"),
                              float("-inf"), float("-inf"), eig_t, dropped, status, reason, eps)

    if np.any(eig.real > thresh):
        return fail(f"A has an eigenvalue with positive real part (max Re = {eig.real.max():.3e}): unstable")
    basis, k = _stable_subspace(A, thresh)
    if k == 0:
        return fail("no eigenvalue with negative real part: nothing to certify")
    restricted = k < n
    As = basis.T @ A @ basis
    stable_mask = eig.real < -thresh
    dropped = tuple(complex(z) for z in eig[~stable_mask])
    Pv = cp.Variable((k, k), symmetric=True)
    cons = [As.T @ Pv + Pv @ As << -eps * np.eye(k), Pv >> np.eye(k)]
    prob = cp.Problem(cp.Minimize(cp.trace(Pv)), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        return fail(f"Clarabel failed: {exc}", k, basis, dropped, "solver error")
    if Pv.value is None:
        return fail(f"LMI infeasible or unsolved ({prob.status})", k, basis, dropped, str(prob.status))
    P, eP, eQ, mP, mQ = _recheck(As, np.asarray(Pv.value), eps, tol)
    residual = max(0.0, eQ + eps, 1.0 - eP)
    ok = bool(mP > 0 and mQ > 0)
    if not ok:
        reason = "float64 re-check failed: P not positive definite or Q not negative definite beyond rounding"
    elif restricted:
        reason = (f"restricted to the {k}-dimensional stable invariant subspace; {n - k} eigenvalue(s) with "
                  f"|Re| <= {thresh:.1e} dropped (degenerate directions, not certified)")
    else:
        reason = "full space"
    return LMICertificate(ok, restricted, n, k, P, basis, eP, eQ, residual, mP, mQ, eig_t, dropped,
                          str(prob.status), reason, eps)
