"""Results of ``flexflock check``: tolerances, divergence, diagnosis, invariants, the report and its text."""
from __future__ import annotations

from dataclasses import dataclass, field

from flexflock_base.settings import settings_type

REPORT_FORMAT = "flexflock-check"
REPORT_VERSION = 1

#: exit code of each outcome of the continuous comparison (2: malformed input; 3: a known mistake's
#: fixed-step map under ``--scheme``, see :data:`.fixedstep.OUTCOME_EXIT`)
CHECK_EXIT = {"match": 0, "mismatch": 1, "incomplete": 4}


@settings_type("check")
@dataclass(frozen=True)
class CheckOptions:
    """Tolerances of ``flexflock check`` (all dimensionless; see the module docstring).

    Attributes
    ----------
    rtol, atol : float
        Comparison: |found - expected| <= S_q (atol + rtol).
    ref_rtol, ref_atol : float
        Integrator tolerances of the reference re-simulation (far below the comparison's).
    explain_ratio : float
        A candidate mistake is named when its median one-step residual is below ``explain_ratio``
        times the reference equations' residual.
    step_rtol : float
        A median one-step residual below this counts as "the equations explain the trace": integrating
        the equations over one sample interval from the trace's state lands within this fraction of
        the interval's step length of the trace's next sample.
    diagnosis_intervals : int
        Sample intervals used by the diagnosis (evenly spread over the trace).
    carry_intervals : int
        Without d columns the diagnosis carries d from interval to interval, over at most this many
        first intervals.
    invariant_factor : float
        Kinematic / rate invariants fail when their violation exceeds this multiple of the same
        quantity on the reference trajectory (plus ``atol`` in the scenario's units).
    replay_tol : float
        Fixed-step replay (``--scheme``): the map from sample k must land on sample k+1 within this
        fraction of each quantity's scale (floating-point agreement: a different summation order or
        a CSV with shortest round-trip decimals stays ~1e-15; 6 printed digits do not).
    grid_rtol : float
        Sample intervals equal (or whole multiples of ``--dt``) to within this fraction of max(1, |t|).
    scheme_hint_ratio : float
        Without ``--scheme``: a fixed-step map of the reference is suggested when its median one-step
        residual is below this fraction of the exact flow's (CVODES) residual on the trace.
    max_split_periods : int
        Logged periods (a bag): an interval spanning dropped messages of at most this many periods is replayed
        with its inner stamps solved for; a longer one is left unchecked (and counted).
    """

    rtol: float = 1e-4
    atol: float = 1e-5
    ref_rtol: float = 1e-10
    ref_atol: float = 1e-12
    explain_ratio: float = 0.2
    step_rtol: float = 1e-3
    diagnosis_intervals: int = 20
    carry_intervals: int = 200
    invariant_factor: float = 10.0
    replay_tol: float = 1e-9
    grid_rtol: float = 1e-9
    scheme_hint_ratio: float = 0.5
    max_split_periods: int = 4


#: the defaults of ``flexflock check``
DEFAULT_TOLERANCES = CheckOptions()


@dataclass(frozen=True)
class Divergence:
    """The first sample where the trace leaves the tolerance band."""

    index: int
    t: float
    kind: str        #: "agent" or "edge"
    where: str       #: "agent 2" / "edge (0, 3)"
    quantity: str    #: "x", "y", "theta", "d"
    column: str      #: CSV column name
    expected: float
    found: float
    error: float
    tolerance: float


@dataclass(frozen=True)
class Candidate:
    name: str
    description: str
    residual: float


@dataclass(frozen=True)
class Diagnosis:
    best: str
    message: str
    candidates: tuple
    noise_floor: float
    details: tuple = ()


@dataclass(frozen=True)
class Invariant:
    name: str
    status: str      #: "pass", "fail" or "not_applicable"
    detail: str


@dataclass(frozen=True)
class CheckReport:
    trace: str
    scenario: str
    n: int
    n_samples: int
    t_range: tuple
    matches: bool
    tolerances: CheckOptions
    first_divergence: Divergence | None
    max_errors: dict
    diagnosis: Diagnosis | None
    invariants: tuple
    reference_status: str
    notes: tuple = field(default=())
    #: ``--scheme``: the fixed-step verdict (a :class:`.fixedstep.FixedStepResult`), which decides the exit code
    fixed_step: object | None = None
    #: ``--advise-dt``: step-size advice per scheme (:class:`.advise.DtAdvice`)
    advice: tuple = field(default=())
    #: samples compared with the reference (fewer than ``n_samples`` when the reference stopped early;
    #: None: all of them)
    compared: int | None = None
    #: time of the last compared sample (set with ``compared``)
    t_compared: float | None = None
    #: the reference run's message (why it stopped, when it stopped early)
    reference_message: str = ""
    #: what the trace's reader adds (a bag: :class:`.bag.BagTrace`, with ``line()`` and ``to_json()``)
    source_info: object | None = None

    @property
    def complete(self) -> bool:
        """The comparison covered every sample of the trace."""
        return self.compared is None or self.compared >= self.n_samples

    @property
    def outcome(self) -> str:
        """Of the continuous comparison: "match", "mismatch", or "incomplete" (no divergence in the samples
        compared, but the reference stopped before the trace's last sample: never reported as a match)."""
        if not self.matches:
            return "mismatch"
        return "match" if self.complete else "incomplete"

    @property
    def exit_code(self) -> int:
        """:data:`CHECK_EXIT` of the outcome; under ``--scheme`` the fixed-step outcome's (0, 3 or 1)."""
        if self.fixed_step is not None:
            return self.fixed_step.exit_code
        return CHECK_EXIT[self.outcome]

    def to_json(self) -> dict:
        def dc(o):
            return None if o is None else {k: getattr(o, k) for k in o.__dataclass_fields__}
        diag = dc(self.diagnosis)
        if diag is not None:
            diag["candidates"] = [dc(c) for c in self.diagnosis.candidates]
            diag["details"] = list(self.diagnosis.details)
        return {"format": REPORT_FORMAT, "version": REPORT_VERSION, "trace": self.trace,
                "scenario": self.scenario, "n": self.n, "n_samples": self.n_samples,
                "t_range": list(self.t_range), "verdict": self.outcome,
                "compared_samples": self.n_samples if self.compared is None else self.compared,
                "tolerances": dc(self.tolerances), "first_divergence": dc(self.first_divergence),
                "max_errors": self.max_errors, "diagnosis": diag,
                "invariants": [dc(i) for i in self.invariants], "reference_status": self.reference_status,
                "reference_message": self.reference_message,
                "notes": list(self.notes),
                "fixed_step": None if self.fixed_step is None else self.fixed_step.to_json(),
                "advice": [a.to_json() for a in self.advice], "exit_code": self.exit_code,
                "bag": None if self.source_info is None else self.source_info.to_json()}

    def lines(self) -> list[str]:
        out = [(f"trace {self.trace} vs scenario {self.scenario!r}: N = {self.n}, {self.n_samples} samples, "
               f"t in [{self.t_range[0]:g}, {self.t_range[1]:g}]")]
        if self.source_info is not None:
            out.append(self.source_info.line())
        tol = self.tolerances
        fs = self.fixed_step
        if fs is not None:
            out.append(f"verdict: {fs.verdict}")
            out.extend(f"  {line}" for line in fs.details())
            if fs.continuous is not None:
                out.append(f"  {fs.continuous.line(fs.scheme)}")
        worst = max((v["ratio"] for v in self.max_errors.values()), default=0.0)
        if self.outcome == "match":
            out.append(f"comparison: MATCH (rtol {tol.rtol:g}, atol {tol.atol:g}; largest error/tolerance "
                       f"{worst:.3g})")
        elif self.outcome == "incomplete":
            k = self.compared
            upto = "none" if self.t_compared is None else f"t = {self.t_compared:g}"
            why = f"{self.reference_status}: {self.reference_message}" if self.reference_message else self.reference_status
            out.append(f"comparison: INCOMPLETE: the reference stopped ({why}) before the trace's "
                       f"end; the {k} of {self.n_samples} samples up to {upto} agree (rtol "
                       f"{tol.rtol:g}, atol {tol.atol:g}; largest error/tolerance {worst:.3g}), the last "
                       f"{self.n_samples - k} (to t = {self.t_range[1]:g}) were not compared")
        else:
            d = self.first_divergence
            out.append(f"comparison: MISMATCH, first divergence at t = {d.t:.6g} (sample {d.index}): "
                       f"{d.where} {d.quantity} (column {d.column}): expected {d.expected:.10g}, found "
                       f"{d.found:.10g} (error {d.error:.3g} > tolerance {d.tolerance:.3g})")
        if self.diagnosis is not None:
            out.append(f"diagnosis: {self.diagnosis.message}")
            out.extend(f"  {line}" for line in self.diagnosis.details)
        out.append("invariants of the trace itself:")
        out.extend(f"  {i.name}: {i.status.upper()} ({i.detail})" for i in self.invariants)
        out.extend(f"note: {n}" for n in self.notes)
        out.extend(f"step-size advice: {a.line()}" for a in self.advice)
        return out

