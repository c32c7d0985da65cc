"""Escape arbitrary text for pdflatex (OT1/T1, no unicode engine).

Every character that LaTeX treats specially is replaced; common non-ASCII characters (Greek letters,
relations, dashes, quotes) become math or text commands; anything else becomes ``[U+XXXX]`` so the
document always compiles. :class:`Tex` marks strings that are already LaTeX (our own math and markup).
"""
from __future__ import annotations

import textwrap
import unicodedata


class Tex(str):
    """A string that is LaTeX already (not escaped again)."""


_SPECIAL = {
    "\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "#": r"\#", "%": r"\%",
    "_": r"\_", "~": r"\~{}", "^": r"\^{}", "<": r"$<$", ">": r"$>$",
    "|": r"$\vert$", '"': r"{\char34}", "\n": " ", "\r": " ", "\t": " ",
    "-": "-{}",  # no -- / --- ligatures: command-line options stay as typed
    "[": "{[}", "]": "{]}",  # never an optional argument (after \\, \item, a command)
}
_GREEK = ["alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda", "mu", "nu", "xi", "omicron", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi", "omega"]
_UNICODE = {chr(0x3B1 + k): rf"$\{name}$" for k, name in enumerate(_GREEK) if name != "omicron"}
_UNICODE.update({chr(0x391 + k): rf"$\{name.capitalize()}$" for k, name in enumerate(_GREEK)
                 if name.capitalize() in ("Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon",
                                          "Phi", "Psi", "Omega")})
_UNICODE.update({
    "\u03c2": r"$\varsigma$", "\u03b5": r"$\varepsilon$", "\u2264": r"$\leq$", "\u2265": r"$\geq$",
    "\u2260": r"$\neq$", "\u2248": r"$\approx$", "\u2192": r"$\to$", "\u2190": r"$\leftarrow$",
    "\u21d2": r"$\Rightarrow$", "\u221e": r"$\infty$", "\u2208": r"$\in$", "\u2209": r"$\notin$",
    "\u00b7": r"$\cdot$", "\u00d7": r"$\times$", "\u2212": "-", "\u00b1": r"$\pm$", "\u2211": r"$\sum$",
    "\u2202": r"$\partial$", "\u2207": r"$\nabla$", "\u221a": r"$\surd$", "\u2200": r"$\forall$",
    "\u2203": r"$\exists$", "\u2016": r"$\|$", "\u2026": r"\dots{}", "\u2013": "--", "\u2014": "---",
    "\u2018": "`", "\u2019": "'", "\u201c": "``", "\u201d": "''", "\u00a0": r"\nobreakspace{}", "\u00b0": r"$^\circ$",
    "\u00b2": r"$^2$", "\u00b3": r"$^3$", "\u2032": r"$'$", "\u2070": r"$^0$", "\u2071": r"$^i$",
})


def tex_escape(text) -> str:
    """Escape ``text`` for use in LaTeX text mode (a :class:`Tex` passes through)."""
    if isinstance(text, Tex):
        return text
    out = []
    for ch in str(text):
        if ch in _SPECIAL:
            out.append(_SPECIAL[ch])
        elif ord(ch) < 128:
            out.append(ch if ch.isprintable() else " ")
        elif ch in _UNICODE:
            out.append(_UNICODE[ch])
        else:
            base = unicodedata.normalize("NFKD", ch).encode("ascii", "ignore").decode()
            out.append(tex_escape(base) if base else f"[U+{ord(ch):04X}]")
    return "".join(out)


def tex_breakable(text) -> str:
    """Escape, and allow line breaks after separators in long tokens (ids, commands, paths)."""
    s = tex_escape(text)
    for sep in ("/", r"\_", ".", ",", "=", "-", ":"):
        s = s.replace(sep, sep + r"\allowbreak{}")
    return s


def verbatim_block(text: str, width: int = 88) -> str:
    """``text`` (e.g. a TOML scenario) as typewriter lines that cannot break out of the environment.

    Each line is escaped (no verbatim environment, so no ``\\end{...}`` injection), hard-wrapped at ``width``
    characters and spaces are kept with ``~``.
    """
    lines = []
    for raw in str(text).replace("\t", "    ").splitlines() or [""]:
        for piece in (textwrap.wrap(raw, width, drop_whitespace=False, replace_whitespace=False) or [""]):
            lines.append(tex_escape(piece).replace(" ", "~") or "~")
    return Tex("{\\ttfamily\\footnotesize\\noindent " + "\\\\\n".join(lines) + "\\par}")
