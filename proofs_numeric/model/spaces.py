"""The search spaces of the claims that quantify over initial conditions (one builder per family).

A builder maps a :class:`~proofs_numeric.core.profiles.Horizon` (from the run profile) to the
:class:`~proofs_numeric.core.search_space.SearchSpace` a campaign searches. Hypotheses that restrict a space
(lambda range, connected initial graph) are stated here, next to the claim's own hypotheses.
"""
from __future__ import annotations

import math
from dataclasses import replace

from proofs_numeric.core.profiles import Horizon
from proofs_numeric.core.search_space import SearchSpace, Variant
from proofs_numeric.equilibria.feasibility import reference_lambda

__all__ = ["DNOM_PAPER", "LAM_MAX_THM2", "R_PAPER", "SPACES"]

R_PAPER, DNOM_PAPER = 10.0, 2.0
LAM_MAX_THM2 = math.log(R_PAPER / DNOM_PAPER)


def static_space(h: Horizon, lam: tuple = (0.01, 2.0)) -> SearchSpace:
    variants = tuple(Variant(n, f) for f in ("quadratic", "cubic") for n in (4, 5))
    return SearchSpace("paper_static_asp_quadratic", variants, lam,
                       (("t_end", h.t_end), ("samples", h.samples), ("d", DNOM_PAPER)),
                       description="complete graph, ASP, quadratic potential, d(0) = d_nom")


def radius_space(h: Horizon) -> SearchSpace:
    variants = (Variant(5, "quadratic", ((-3.0, 3.0), (-3.0, 3.0))),
                Variant(5, "cubic", ((-2.5, 2.5), (-2.2, 2.2))),
                Variant(4, "quadratic", ((-3.0, 3.0), (-3.0, 3.0))))
    return SearchSpace("paper_switching_asp_cubic", variants, (0.01, LAM_MAX_THM2),
                       (("t_end", h.t_end), ("samples", h.samples)), require_connected=True,
                       description=f"radius graph r = {R_PAPER}, log barrier, ASP, d(0) = d_nom, "
                                   "0 < lambda <= ln(r/d_nom)")


def compare_space(h: Horizon) -> SearchSpace:
    return SearchSpace("paper_static_asp_cubic", (Variant(5, "cubic", ((-2.0, 2.0), (0.5, 2.0))),), (1.0, 1.0),
                       (("t_end", h.t_end), ("samples", h.samples)), min_n=5,
                       description="Fig. 1 setting: N = 5 complete, cubic field, lambda = 1, flexible d(0) = 0 "
                                   "vs standard (fixed D* = d_nom), same positions and headings")


def static_feasible_space(h: Horizon) -> SearchSpace:
    """Repaired Theorem 1: the static space restricted to lambda > lambda*_N (the feasibility threshold of the
    complete graph on N agents), nothing else changed."""
    sp = static_space(h)
    floors = tuple((n, reference_lambda(n)) for n in sorted({v.n for v in sp.variants}))
    return replace(sp, lam_above=floors, description=sp.description + "; lambda above the feasibility threshold")


def radius_rational_space(h: Horizon) -> SearchSpace:
    """Repaired Theorem 2: the radius space with the rational barrier p = r^2 e^2 / (2 mu (r - mu)) in place of the
    log barrier, nothing else changed (0 < lambda <= ln(r/d_nom), joins at mu = r (1 - join_margin))."""
    sp = radius_space(h)
    return replace(sp, overrides=sp.overrides + (("potential", "rational_barrier"),),
                   description=f"radius graph r = {R_PAPER}, rational barrier r^2 e^2/(2 mu (r - mu)), ASP, d(0) = d_nom, "
                               "0 < lambda <= ln(r/d_nom), join at mu = r (1 - join_margin)")


def radius_rational_feasible_space(h: Horizon) -> SearchSpace:
    """The next repair: the rational-barrier radius space restricted to lambda > lambda*_N, the feasibility
    threshold of the complete graph on N agents (every graph on N agents is a subgraph of K_N, so e = 0 is
    reachable on whatever final graph the run ends with); nothing else changed."""
    sp = radius_rational_space(h)
    floors = tuple((n, reference_lambda(n)) for n in sorted({v.n for v in sp.variants}))
    return replace(sp, lam_above=floors, description=sp.description + "; lambda above the feasibility threshold")


#: family -> builder(Horizon) -> SearchSpace
SPACES = {"static": static_space, "radius": radius_space, "compare": compare_space,
          "static_feasible": static_feasible_space, "radius_rational": radius_rational_space,
          "radius_rational_feasible": radius_rational_feasible_space}
