"""The run profiles ("quick", "full") as objects: every budget and domain size a verdict depends on.

A profile name is decoded once, by :func:`profile_named`, at the command line (or by
:meth:`~proofs_numeric.checkers.RunContext.named`); from there the :class:`RunProfile` (or the part of it a
computation uses) travels as the object: checkers, campaign tasks and witness jobs carry it, also to Dask
workers (it pickles), so a customised profile (``dataclasses.replace``) reaches them unchanged. Nothing
downstream looks a profile up by its name. :func:`RunProfile.to_dict` is what the ledger manifest records.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.interval import BranchAndBoundOptions

__all__ = [
    "PROFILES",
    "CampaignProfile",
    "CertificateProfile",
    "FeasibilityProfile",
    "Horizon",
    "RunProfile",
    "SamplingProfile",
    "ScaleProfile",
    "StationaryProfile",
    "profile_named",
]


@dataclass(frozen=True)
class Horizon:
    """Simulation horizon of one search-space family."""

    t_end: float
    samples: int


@dataclass(frozen=True)
class CampaignProfile:
    """Campaign size: simulations per search run by space family (a radius-graph run with located
    switches costs about ten static runs), replicates (seeds) K, methods, shrink budget, horizons.

    ``power_study``: a claim's ``min_reps`` (K >= 10 seeds per method, to measure the falsification power of
    the searches: median simulations to the first witness) applies only where this is True. The quick
    profile gives each claim its verdict at the profile's K; the power study is the full profile's (it was
    two thirds of a quick campaign's simulations)."""

    budgets: tuple      # ((space family, simulations per run), ...)
    reps: int
    horizons: tuple     # ((space family, Horizon), ...)
    methods: tuple = ("nelder-mead", "random")
    shrink_sims: int = 12
    seed: int = 20240601
    power_study: bool = True

    def budget(self, family: str) -> int:
        return dict(self.budgets)[family]

    def horizon(self, family: str) -> Horizon:
        return dict(self.horizons)[family]


@dataclass(frozen=True)
class CertificateProfile:
    """Domains and budgets of the interval certificates.

    Attributes
    ----------
    lam_max : float
        lambda ranges over (0, lam_max].
    r_box, d_nom_box : (float, float)
        Closed boxes of the sensing range r and d_nom for ``lambda_condition`` (need d_nom < r).
    tail_a : float
        |x| <= tail_a by enclosure, beyond by tail maps.
    options : BranchAndBoundOptions
    """

    lam_max: float
    r_box: tuple
    d_nom_box: tuple
    tail_a: float
    options: BranchAndBoundOptions


@dataclass(frozen=True)
class FeasibilityProfile:
    """Multi-start sizes of the feasibility threshold search and the drift demonstrations."""

    ns: tuple
    fields: tuple
    n_starts: int
    drift: tuple        # ((field, N), ...)


@dataclass(frozen=True)
class StationaryProfile:
    """Stationary-point search: starts per problem, points analysed, agent counts, radius-graph problems."""

    n_starts: int
    max_points: int
    ns: tuple
    radius_ns: tuple


@dataclass(frozen=True)
class SamplingProfile:
    """Sample counts of the sampling checkers (random states, simulations, Hypothesis examples)."""

    pointwise_states: int
    thm1_sims: int
    thm2_sims: int
    section_sims: int
    hypothesis_examples: int


@dataclass(frozen=True)
class ScaleProfile:
    """Theorem 2's claims at scale (:mod:`proofs_numeric.sampling.scale`): lattice runs per agent count.

    Attributes
    ----------
    runs : tuple of (int, int)
        (N, number of lattice seeds) pairs; seeds 0 .. k-1.
    t_end : float
        Horizon of every run (convergence candidates are confirmed on ``confirm_factor`` x it).
    samples : int
        Output samples per run.
    potential : str
        The paper's log barrier (another potential only in planted tests: outside Theorem 2's hypotheses).
    engine : str
        Simulator engine of every run and re-check. "compiled" (kernels compiled once per model, topology as
        data): on this lattice with a fresh cache it is many times faster than "cvodes", whose native library
        is compiled per topology (for each new N: the cost of a cold run), with the same joins; it is what
        "auto" picks above 40 agents. The lattice is not stiff for RK45; "auto" keeps N <= 40 on CVODES by
        policy.
    """

    runs: tuple
    t_end: float
    samples: int
    potential: str = "log_barrier"
    engine: str = "compiled"


@dataclass(frozen=True)
class RunProfile:
    """Everything a profile fixes."""

    name: str
    sampling: SamplingProfile
    campaigns: CampaignProfile
    certificates: CertificateProfile
    feasibility: FeasibilityProfile
    stationary: StationaryProfile
    scale: ScaleProfile = ScaleProfile(((10, 2), (100, 1)), 10.0, 41)

    def to_dict(self) -> dict:
        return asdict(self)


_NS = (3, 4, 5, 6, 7, 8)

PROFILES: dict[str, RunProfile] = {
    "quick": RunProfile(
        "quick",
        SamplingProfile(pointwise_states=40, thm1_sims=3, thm2_sims=2, section_sims=4, hypothesis_examples=25),
        CampaignProfile((("static", 40), ("radius", 16), ("compare", 16)), reps=3, shrink_sims=8, power_study=False,
                        horizons=(("static", Horizon(60.0, 121)), ("radius", Horizon(20.0, 41)),
                                  ("compare", Horizon(60.0, 601)))),
        CertificateProfile(3.0, (5.0, 20.0), (0.5, 4.0), 4.0, BranchAndBoundOptions(max_boxes=5_000, prec_bits=64)),
        FeasibilityProfile(_NS, ("quadratic", "cubic"), 16, (("quadratic", 4), ("quadratic", 5), ("cubic", 5))),
        StationaryProfile(n_starts=10, max_points=3, ns=(5,), radius_ns=(5,)),
        # N = 100 is three runs (one run, its tight re-run, the 3x tight convergence confirmation)
        ScaleProfile(((10, 2), (100, 1)), 10.0, 41)),
    "full": RunProfile(
        "full",
        SamplingProfile(pointwise_states=400, thm1_sims=25, thm2_sims=20, section_sims=30, hypothesis_examples=300),
        CampaignProfile((("static", 300), ("radius", 120), ("compare", 150)), reps=10, shrink_sims=40,
                        horizons=(("static", Horizon(150.0, 301)), ("radius", Horizon(60.0, 121)),
                                  ("compare", Horizon(150.0, 1501)))),
        CertificateProfile(20.0, (1.0, 100.0), (0.05, 0.95), 8.0,
                           BranchAndBoundOptions(max_boxes=200_000, max_depth=60, prec_bits=128)),
        FeasibilityProfile(_NS, ("quadratic", "cubic"), 120,
                           (("quadratic", 4), ("quadratic", 5), ("cubic", 4), ("cubic", 5))),
        StationaryProfile(n_starts=60, max_points=8, ns=_NS, radius_ns=(5, 6, 7, 8)),
        ScaleProfile(((10, 10), (100, 3), (1000, 2)), 10.0, 41)),
}


def profile_named(name: str) -> RunProfile:
    """The registered profile called ``name`` (the command line's ``--profile``)."""
    if not isinstance(name, str) or name not in PROFILES:
        raise InvalidArgument(f"unknown profile {name!r} (known: {', '.join(PROFILES)})")
    return PROFILES[name]
