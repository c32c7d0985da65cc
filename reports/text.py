"""Short text of ledger values for both renderings: anchors (:func:`slug`), values, parameter sets."""
from __future__ import annotations

import json
import re


def slug(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower()
    return s or "x"


def fmt_value(v) -> str:
    """Short text for a JSON value (floats to 6 significant digits, long lists summarised)."""
    if isinstance(v, bool) or v is None:
        return json.dumps(v)
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return v
    if isinstance(v, (list, tuple)):
        if len(v) > 8:
            nums = [x for x in v if isinstance(x, (int, float)) and not isinstance(x, bool)]
            rng = f", min {min(nums):.4g}, max {max(nums):.4g}" if len(nums) == len(v) else ""
            return f"[{len(v)} values{rng}]"
        return "[" + ", ".join(fmt_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {fmt_value(x)}" for k, x in v.items()) + "}"
    return str(v)


def shorten(text: str, n: int) -> str:
    """``text`` on one line, cut to ``n`` characters with '...' (the full text stays in the detail sections)."""
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[: n - 3].rstrip() + "..."


def phrase(text: str, n: int) -> str:
    """A whole phrase of ``text`` of at most ``n`` characters for a table cell: its first clause (up to "; "),
    else its words up to the last ", " or " " boundary before ``n``, never a cut word; the cell links to the
    whole text."""
    text = " ".join(str(text).split())
    if len(text) <= n:
        return text
    first = text.split("; ")[0]
    if len(first) <= n:
        return first
    cut = text[:n]
    for sep in (", ", " "):
        k = cut.rfind(sep)
        if k > n // 3:
            return cut[:k]
    return cut


def fmt_params(params: dict) -> str:
    return ", ".join(f"{k} = {fmt_value(v)}" for k, v in params.items()) if params else "(none)"


__all__ = ["fmt_params", "fmt_value", "phrase", "shorten", "slug"]


#: solver and library names in the ledger's method strings -> what they do, in words: the main report speaks
#: a referee's language, the appendix (per-result detail) keeps the ledger's strings with the tools' names.
#: Applied in order; the longer phrases first, so that a shorter one never splits them.
METHOD_WORDS = (
    ("symbolic (sympy): sympy: ", "symbolic: "),
    ("symbolic (sympy limits)", "symbolic limits"),
    ("symbolic (sympy)", "symbolic"),
    ("sympy: ", ""),
    ("arb branch-and-bound (python-flint)", "interval-arithmetic branch and bound"),
    ("multi-start CasADi+IPOPT stationary search", "multi-start search for stationary points"),
    ("Lyapunov LMI (Clarabel)", "Lyapunov LMI (semidefinite program)"),
    ("(CasADi AD)", "(automatic differentiation)"),
    ("simulation (CVODES)", "simulation (adaptive stiff integrator)"),
    ("limit = oo", "limit = infinity"),
)


def method_words(text: str) -> str:
    """``text`` (a method or check detail of the ledger) with the tools' names replaced by :data:`METHOD_WORDS`."""
    text = str(text)
    for name, words in METHOD_WORDS:
        text = text.replace(name, words)
    return text

