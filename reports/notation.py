"""The paper's symbol names in the ledger's plain sentences, typeset as the paper writes them.

The ledger writes symbols in ASCII (``K_ij``, ``o_mu_ij``, ``D*_ij``, ``ds_ij/dd_ij``, ``E_i^2``). In the PDF an
escaped underscore is a rule that text extraction reads as a space ("K ij"), and "K_ij" is not how the paper
writes K_{ij} anyway. :func:`symbols_tex` turns each symbol name into math (``$K_{ij}$``) and escapes the rest;
:func:`symbols_html` does the same with ``<i>K</i><sub>ij</sub>``. Identifiers that only contain a symbol name
(claim ids such as ``K_ij_positive``, ``eq:K_ij``) are left as text: a symbol is a whole word.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from markupsafe import Markup, escape

from .texescape import Tex, tex_escape

#: the paper's symbols (ASCII spelling -> LaTeX), longest first where one spelling starts another
BASES = {"o_mu": r"o_{\mu", "mu": r"\mu", "beta": r"\beta", "omega": r"\omega", "theta": r"\theta",
         "lambda": r"\lambda", "rho": r"\rho", "D*": "D^*", "K": "K", "H": "H", "e": "e", "s": "s", "d": "d",
         "D": "D", "P": "P", "N": "N", "E": "E", "X": "X", "p": "p", "v": "v", "V": "V", "k": "k", "z": "z",
         "u": "u", "G": "G", "sum": r"\sum", "lambda*": r"\lambda^*"}
#: ASCII relations -> (LaTeX, HTML)
_OPS = {"<=": (r"\leq", "\u2264"), ">=": (r"\geq", "\u2265"), "->": (r"\to", "\u2192"), "!=": (r"\neq", "\u2260")}
#: Greek letters the ledger spells out, typeset as letters where they stand alone ("max mu / min mu")
GREEK_WORDS = {"lambda": r"\lambda", "mu": r"\mu", "rho": r"\rho", "theta": r"\theta", "omega": r"\omega",
               "beta": r"\beta", "eps": r"\varepsilon"}
#: HTML of the Greek bases
_HTML_BASE = {"mu": "\u03bc", "beta": "\u03b2", "omega": "\u03c9", "theta": "\u03b8", "lambda": "\u03bb",
              "rho": "\u03c1", "D*": "D*", "sum": "\u03a3", "lambda*": "\u03bb*", "eps": "\u03b5"}
#: subscripts the paper and the ledger use (edge, agent, named constants, bounds)
_WORD_SUBSCRIPTS = frozenset(("nom", "lo", "hi", "min", "max", "asp"))   #: words, set upright
SUBSCRIPTS = ("ij", "ji", "ik", "jk", "i", "j", "k", "nom", "lo", "hi", "min", "max", "asp", "f", "x", "y", "c", "N",
              "0", "1", "2", "3", "4", "5", "6", "7", "8")


@dataclass(frozen=True)
class SymbolPattern:
    """How a symbol name is recognised in a sentence: a whole word, optionally a derivative's "d" in front
    (``ds_ij``, ``dd_ij``, ``dP_i``) and a power after it (``E_i^2``)."""

    bases: tuple = tuple(BASES)
    subscripts: tuple = SUBSCRIPTS

    def compile(self) -> re.Pattern:
        base = "|".join(re.escape(b) for b in sorted(self.bases, key=len, reverse=True))
        sub = "|".join(re.escape(s) for s in sorted(self.subscripts, key=len, reverse=True))
        greek = "|".join(sorted(GREEK_WORDS, key=len, reverse=True))
        return re.compile(rf"(?<![A-Za-z0-9_:*.])(?:(?P<d>d(?=(?:{base})_))?(?P<base>{base})_(?P<sub>{sub})"
                          rf"(?:\^(?P<pow>-?[0-9]+))?(?![A-Za-z0-9_])"
                          rf"|e\^(?P<neg>-)?(?P<lam>\u03bb|lambda)(?![A-Za-z0-9_])"
                          rf"|(?P<greek>{greek})(?P<star>\*)?(?![A-Za-z0-9_*]))"
                          rf"|(?<=[A-Za-z0-9)])\^(?P<sup>-?[0-9]+)(?![0-9])"
                          rf"|(?<![<>=!-])(?P<op><=|>=|->|!=)(?![<>=])")


SYMBOL = SymbolPattern().compile()


def _tex(m: re.Match) -> str:
    if m.group("lam"):       # a bound of s: e^lambda, e^-lambda
        return "$e^{" + ("-" if m.group("neg") else "") + r"\lambda}$"
    if m.group("greek"):
        return "$" + GREEK_WORDS[m.group("greek")] + ("^*" if m.group("star") else "") + "$"
    if m.group("sup"):
        return "$^{" + m.group("sup") + "}$"
    if m.group("op"):
        return "$" + _OPS[m.group("op")][0] + "$"
    base, sub = m.group("base"), m.group("sub")
    sub = rf"\mathrm{{{sub}}}" if sub in _WORD_SUBSCRIPTS else sub
    body = BASES[base] + "_{" + sub + "}" + ("}" if base == "o_mu" else "")
    if m.group("pow"):
        body += "^{" + m.group("pow") + "}"
    return "$" + (r"\mathrm{d}" if m.group("d") else "") + body + "$"


def _html(m: re.Match) -> str:
    if m.group("lam"):
        return "<i>e</i><sup>" + ("\u2212" if m.group("neg") else "") + "\u03bb</sup>"
    if m.group("greek"):
        return _HTML_BASE[m.group("greek")] + ("*" if m.group("star") else "")
    if m.group("sup"):
        return f"<sup>{m.group('sup')}</sup>"
    if m.group("op"):
        return _OPS[m.group("op")][1]
    base, sub = m.group("base"), m.group("sub")
    if base == "o_mu":
        body = f"<i>o</i><sub>\u03bc<sub>{sub}</sub></sub>"
    else:
        b = _HTML_BASE.get(base, base)
        body = (f"<i>{b}</i>" if b.isalpha() and len(b) == 1 and b.isascii() else b) + f"<sub>{sub}</sub>"
    if m.group("pow"):
        body += f"<sup>{m.group('pow')}</sup>"
    return ("d" if m.group("d") else "") + body


def _render(text: str, symbol, plain) -> str:
    out, at = [], 0
    for m in SYMBOL.finditer(text):
        out.append(plain(text[at:m.start()]))
        out.append(symbol(m))
        at = m.end()
    out.append(plain(text[at:]))
    return "".join(out)


#: an equation's label as the paper's LaTeX source names it, in parentheses ("eq. (term_1)", "eq. after (sij_dot)",
#: "eq. (beta)"): a name, not a formula, so a reference keeps it as written
LABEL = re.compile(r"\((?P<label>[A-Za-z][A-Za-z0-9_]*)\)")


def refs_html(text) -> Markup:
    """An equation reference (``"eq. after (term_1): K_ij"``) for the HTML: the symbol names as in
    :func:`symbols_html`, the labels in parentheses as written (``(E_i)`` and ``(beta)`` name equations)."""
    if isinstance(text, Markup):
        return text
    text, out, at = str(text), [], 0
    for m in LABEL.finditer(text):
        out += [str(symbols_html(text[at:m.start()])), str(escape(m.group(0)))]
        at = m.end()
    out.append(str(symbols_html(text[at:])))
    return Markup("".join(out))


def symbols_tex(text) -> Tex:
    """``text`` escaped for LaTeX, with the paper's symbol names as math (a :class:`Tex` passes through)."""
    if isinstance(text, Tex):
        return text
    return Tex(_render(str(text), _tex, tex_escape))


def symbols_html(text) -> Markup:
    """``text`` HTML-escaped, with the paper's symbol names as italic letters with subscripts."""
    if isinstance(text, Markup):
        return text
    return Markup(_render(str(text), _html, lambda s: str(escape(s))))


__all__ = ["LABEL", "SYMBOL", "SymbolPattern", "refs_html", "symbols_html", "symbols_tex"]
