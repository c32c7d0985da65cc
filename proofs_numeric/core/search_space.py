"""Search spaces of the falsification campaigns: the unit cube [0, 1]^D decoded into scenarios.

Every search method (optimiser or uniform random sampling) works on the same unit cube, so a budget of
B points means the same thing for both. A point u (D,) decodes as

    u[0]                      variant selector (only if there is more than one variant): floor(u0 K)
    u[1 : 1 + 3 Nmax]         x, y, theta of up to Nmax agents (each scaled into its box; a variant with
                              N < Nmax ignores the trailing coordinates)
    u[-1]                     lambda, scaled into ``lam`` (only if the range is not a single value)

A *variant* fixes the discrete choices (N, field, position box). The space fixes the rest of the
scenario (``base`` built-in plus ``overrides``). Points that violate the claim's hypotheses (initial radius
graph not connected, coinciding gradients, ...) decode to an :class:`Invalid` with the reason: a search
counts them against its budget but they cost no simulation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flexflock_base.errors import InputError
from flexflock_ref import Scenario, load_scenario
from flexflock_ref.graph import gradient_points, initial_edges, is_connected


@dataclass(frozen=True)
class Variant:
    """Discrete choices of one part of a search space.

    Attributes
    ----------
    n : int
        Number of agents.
    field : str
        "quadratic" | "cubic" (or a field expression).
    box : ((xlo, xhi), (ylo, yhi))
        Initial positions are drawn in this box.
    """

    n: int
    field: str
    box: tuple = ((-2.0, 2.0), (-2.0, 2.0))


@dataclass(frozen=True)
class Invalid:
    """A point outside the claim's hypotheses (no simulation is run)."""

    reason: str


@dataclass(frozen=True)
class SearchSpace:
    """A box of initial conditions and parameters around a base scenario.

    Attributes
    ----------
    base : str
        Built-in scenario every decoded scenario starts from.
    variants : tuple of Variant
    lam : (lo, hi)
        lambda range (closed); lo == hi fixes lambda.
    overrides : tuple of (key, value)
        Further ``Scenario.with_overrides`` fields (potential, graph, r, t_end, samples, d, ...).
    require_connected : bool
        Initial graph must be connected (Theorem 2's hypothesis); otherwise the point is invalid.
    description : str
        One line for the verdict's ``domain``.
    min_n : int
        The shrinker never removes agents below this (a claim about N = 5 keeps N = 5).
    lam_above : tuple of (int, float)
        Per N, lambda must exceed this strict lower bound (a repaired claim's hypothesis, e.g. the
        feasibility threshold lambda*_N); a point below it is outside the hypotheses (Invalid).
    """

    base: str
    variants: tuple
    lam: tuple
    overrides: tuple = ()
    require_connected: bool = False
    description: str = ""
    theta_range: tuple = field(default=(-math.pi, math.pi))
    min_n: int = 2
    lam_above: tuple = ()

    @property
    def n_max(self) -> int:
        return max(v.n for v in self.variants)

    @property
    def has_selector(self) -> bool:
        return len(self.variants) > 1

    @property
    def has_lambda(self) -> bool:
        return self.lam[1] > self.lam[0]

    @property
    def dim(self) -> int:
        return int(self.has_selector) + 3 * self.n_max + int(self.has_lambda)

    def base_scenario(self) -> Scenario:
        return load_scenario(self.base).with_overrides(**dict(self.overrides))

    def variant_of(self, u: np.ndarray) -> Variant:
        if not self.has_selector:
            return self.variants[0]
        k = min(math.floor(float(u[0]) * len(self.variants)), len(self.variants) - 1)
        return self.variants[max(k, 0)]

    def decode(self, u) -> Scenario | Invalid:
        """Scenario of the point u (D,) in [0, 1]^D (clipped), or :class:`Invalid`."""
        u = np.clip(np.asarray(u, dtype=float).reshape(-1), 0.0, 1.0)
        if u.size != self.dim:
            raise ValueError(f"point has {u.size} coordinates, the space has {self.dim}")
        var = self.variant_of(u)
        off = int(self.has_selector)
        m = self.n_max
        (xlo, xhi), (ylo, yhi) = var.box
        x = xlo + (xhi - xlo) * u[off:off + var.n]
        y = ylo + (yhi - ylo) * u[off + m:off + m + var.n]
        tlo, thi = self.theta_range
        th = tlo + (thi - tlo) * u[off + 2 * m:off + 2 * m + var.n]
        lo = max(self.lam[0], dict(self.lam_above).get(var.n, self.lam[0]))
        # a floor of the hypotheses maps the unit coordinate onto (floor, hi]: no point of the cube is wasted
        # on lambda values outside them (u = 0 is the floor itself, rejected by build)
        lam = lo + (self.lam[1] - lo) * u[-1] if self.has_lambda else self.lam[0]
        return self.build(var.field, x, y, th, lam)

    def build(self, field_spec: str, x, y, theta, lam: float) -> Scenario | Invalid:
        """Scenario with explicit arrays (used by decode and by the shrinker), hypotheses checked."""
        if not (self.lam[0] - 1e-12 <= lam <= self.lam[1] + 1e-12) or lam <= 0:
            return Invalid(f"lambda = {lam:.6g} outside ({self.lam[0]}, {self.lam[1]}]")
        floor = dict(self.lam_above).get(len(x))
        if floor is not None and lam <= floor:
            return Invalid(f"lambda = {lam:.6g} <= {floor:.6g} (hypothesis of the claim for N = {len(x)})")
        try:
            sc = self.base_scenario().with_overrides(field=field_spec, x=list(map(float, x)),
                                                     y=list(map(float, y)), theta=list(map(float, theta)),
                                                     lam=float(lam))
        except InputError as exc:
            return Invalid(exc.problem)
        if self.require_connected:
            X = gradient_points(sc.field, np.asarray(sc.x), np.asarray(sc.y))
            e0 = initial_edges(sc, X)
            if not e0 or not is_connected(sc.n, np.asarray(e0)):
                return Invalid("initial graph not connected")
        return sc

    def encode_lambda_bounds(self) -> str:
        return f"lambda in [{self.lam[0]:.4g}, {self.lam[1]:.4g}]"

    def domain(self) -> str:
        parts = [f"N={v.n} {v.field} box x{list(v.box[0])} y{list(v.box[1])}" for v in self.variants]
        extra = ", ".join(f"{k}={v}" for k, v in self.overrides)
        return (f"{self.description}; " if self.description else "") + "; ".join(parts) + \
            f"; theta in [-pi, pi); {self.encode_lambda_bounds()}; base {self.base} ({extra})" + \
            ("; initial graph connected" if self.require_connected else "") + \
            "".join(f"; N = {n}: lambda > {f:.6g}" for n, f in self.lam_above)
