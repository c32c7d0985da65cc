"""The command line's conventions, one implementation for every subcommand (issue 23 item 5).

* **JSON output**: ``--json [PATH]`` (:func:`add_json`, :func:`json_target`, :func:`emit_json`): with a PATH
  the JSON is written there atomically, without one (or with ``-``) it is printed on stdout.
* **Output paths**: ``-o/--out`` names a file (:func:`out_file`, suffix checked) or a folder (:func:`out_dir`),
  checked before any work: the right kind, a writable parent.
* **The output is not an input**: an output path that resolves to one of the command's inputs is refused
  (:func:`not_an_input`; :func:`out_file` and :func:`json_target` take the inputs), as are two outputs that
  are the same file (:func:`distinct_outputs`).
* **Ranges**: a numeric flag's valid interval is a :class:`Range` (nan and inf never pass); :func:`check_ranges`
  checks a table of them; :func:`integer` and :func:`positive` are the common cases.

Every refusal is an :class:`InputError` with ``source = "command line"`` (or the offending path) and
``field`` = the flag, so the dispatcher prints one line and exits 2.
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from .atomic import write_text
from .errors import InputError
from .inputs import check_output
from .limits import LIMITS

#: the ``source`` of a command-line error (the flag is its ``field``)
SRC = "command line"
#: :func:`json_target`'s value for "print the JSON on stdout"
STDOUT = "-"


def refuse(flag: str, problem: str) -> InputError:
    """The error of a refused flag value (raise it)."""
    return InputError(problem, source=SRC, field=flag)


# ---- JSON output ----------------------------------------------------------------------------------------
def add_json(parser, what: str, *, metavar: str = "PATH") -> None:
    """``--json [PATH]``: the same option everywhere (PATH: write there; no PATH or '-': stdout)."""
    parser.add_argument("--json", nargs="?", const=STDOUT, default=None, metavar=metavar,
                        help=f"{what} as JSON: written to PATH (atomically), or printed on stdout without PATH "
                             "or with '-'")


def json_target(value, flag: str = "--json", *, inputs: dict | None = None) -> str | Path | None:
    """None (no JSON), :data:`STDOUT`, or a checked ``.json`` output path that is none of ``inputs``."""
    if value is None or value == STDOUT:
        return value
    return out_file(flag, value, suffix=".json", inputs=inputs)


def emit_json(obj, target) -> None:
    """Print ``obj`` as JSON (``target`` is :data:`STDOUT`) or write it atomically to ``target``."""
    text = json.dumps(obj, indent=2, default=str) + "\n"
    if target == STDOUT:
        sys.stdout.write(text)
    elif target is not None:
        write_text(target, text)


# ---- output paths ---------------------------------------------------------------------------------------
def out_file(flag: str, value, *, suffix: str | None = None, inputs: dict | None = None) -> Path:
    """An output file: not a folder, ending in ``suffix``, in a writable folder, and none of ``inputs``."""
    out = check_output(value, flag=flag, suffix=suffix)
    not_an_input(flag, out, inputs or {})
    return out


def out_dir(flag: str, value) -> Path | None:
    """An output folder: refused when it is a file or its first existing parent is not writable."""
    return None if value is None else check_output(value, flag=flag, is_dir=True)


def not_an_input(flag: str, out, inputs: dict) -> None:
    """Refuse ``out`` when it is one of ``inputs`` (input flag -> path, or a list of paths; missing paths and
    built-in names are no files and pass)."""
    target = Path(out).resolve()
    for name, paths in inputs.items():
        for p in paths if isinstance(paths, (list, tuple)) else (paths,):
            if p is not None and Path(p).exists() and Path(p).resolve() == target:
                raise InputError(f"is the {name} input itself; give another name", source=str(out), field=flag)


def distinct_outputs(outputs: dict) -> None:
    """Refuse two outputs (flag -> path) that are the same file."""
    seen: dict = {}
    for flag, p in outputs.items():
        if p is None:
            continue
        key = Path(p).resolve()
        if key in seen:
            raise InputError(f"is also the output of {seen[key]}; give another name", source=str(p), field=flag)
        seen[key] = flag


# ---- ranges ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Range:
    """A numeric flag's valid interval: ``lo < v`` (``lo <= v`` if ``lo_closed``) and ``v <= hi`` (``<`` if not
    ``hi_closed``); nan and inf never pass."""

    lo: float
    hi: float
    lo_closed: bool = True
    hi_closed: bool = True

    def text(self) -> str:
        return f"{'[' if self.lo_closed else '('}{self.lo:g}, {self.hi:g}{']' if self.hi_closed else ')'}"

    def ok(self, v: float) -> bool:
        return (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                and (v >= self.lo if self.lo_closed else v > self.lo)
                and (v <= self.hi if self.hi_closed else v < self.hi))

    def check(self, flag: str, v):
        """``v`` when it lies in the range (None passes: the flag was not given)."""
        if v is not None and not self.ok(v):
            raise refuse(flag, f"must lie in {self.text()}, got {v!r}")
        return v


def check_ranges(args, rules: dict) -> None:
    """Check every flag of ``rules`` (``"--flag-name"`` -> :class:`Range`) on the parsed ``args``."""
    for flag, rule in rules.items():
        rule.check(flag, getattr(args, flag.lstrip("-").replace("-", "_")))


def integer(flag: str, value: int, lo: int, hi: int, *, why: str = "") -> int:
    """An integer in [lo, hi] (``why`` names the limit)."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        shown = repr(value) if not isinstance(value, int) or abs(value) < 10**15 else f"a {len(str(value))}-digit integer"
        raise refuse(flag, f"must be an integer in [{lo}, {hi}]{f' ({why})' if why else ''}, got {shown}")
    return value


def positive(flag: str, value: float, *, hi: float = LIMITS.max_abs_value) -> float:
    """A positive finite number of magnitude at most ``hi``."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 < value <= hi):
        raise refuse(flag, f"must be a positive finite number at most {hi:g}, got {value!r}")
    return float(value)
