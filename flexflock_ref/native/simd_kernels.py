"""Generated scalar kernels turned into loops gcc vectorises (SIMD over agents or over edges).

``ca.CodeGenerator`` emits one scalar function per kernel: ``a0 = arg[k] ? arg[k][i] : 0; ...;
if (res[k] != 0) res[k][i] = aN;``. Called once per edge through an array of pointers, gcc can
neither inline it across the pointer tests nor vectorise its ``tanh``/``exp`` calls. This module
rewrites that body (mechanically: the expressions stay the generated ones, no equation is written
here) into a loop over a chunk of ``c`` elements in structure-of-arrays layout, input element
``arg[k][i]`` -> ``in<k>_<i>[u]`` (or ``uni<k>[i]`` for an input shared by all elements, e.g. the
parameters), output ``res[k][i]`` -> ``out<k>_<i>[u]``, under ``#pragma omp simd``. With
``-fopenmp-simd -fno-math-errno`` gcc then calls glibc's vector maths (libmvec: 4 doubles per call
with AVX2) for the transcendental functions (8 doubles per call with AVX-512, see SIMD_FLAGS).

Floating-point semantics: no ``-ffast-math`` (which changes rounding process-wide); ``-ffp-contract=off``
keeps every + and * rounded as written; ``-fno-math-errno`` only stops the maths functions setting
``errno``. libmvec's functions are accurate to 4 ulp (libm's to 1), so results differ from the scalar
library at the level of rounding (tested against the CasADi graph like the scalar driver).

A body using anything else (work vectors, CasADi helper functions other than ``sq``, sparse inputs)
is not rewritten: :func:`chunk_loop` returns None and the caller keeps the scalar driver.
"""
from __future__ import annotations

import re

import casadi as ca

#: gcc flags of the vectorised library: -march=native for the host's vector width (the cache key
#: then includes the host CPU, see :func:`cpu_tag`). ``-mprefer-vector-width=512``: on a host with
#: AVX-512 gcc otherwise keeps 256-bit vectors (libmvec's 4-wide calls); with it the 8-wide ones
#: (no effect on a host without AVX-512). ``-fno-builtin-sin -fno-builtin-cos``: gcc otherwise merges
#: a sin and a cos of one angle into a scalar ``sincos`` call, which keeps the agent loop from being
#: vectorised; libmvec's sin and cos then run as for every other function here. Both shorten the
#: right-hand side of the large lattices (benchmarks/bench_simulate.py prints its time per RHS).
#: Rounding-level changes only (libmvec's 4 ulp, as the module docstring says).
SIMD_FLAGS = ("-O3", "-march=native", "-mprefer-vector-width=512", "-ffp-contract=off", "-fno-math-errno",
              "-fopenmp-simd", "-fno-builtin-sin", "-fno-builtin-cos")

#: glibc's libmvec functions (>= 2.35) given a SIMD declaration when a kernel calls them
VECTOR_MATHS = ("exp", "log", "sin", "cos", "tan", "tanh", "sinh", "cosh", "atan", "atan2", "pow",
                "log1p", "expm1", "asin", "acos", "erf")

_ARG = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES = re.compile(r"if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=")
_ALLOWED = re.compile(r"^\s*(casadi_real [a0-9, ]+;|a\d+=.*;|out\d+_\d+\[u\]=a\d+;|)\s*$")


def _body(fn: ca.Function) -> str | None:
    cg = ca.CodeGenerator("ff_simd_probe", {"with_header": False})
    cg.add(fn)
    src = cg.dump()
    start = src.find("static int casadi_f0(")
    if start < 0:
        return None
    open_ = src.index("{", start) + 1
    end = src.index("return 0;", open_)
    return src[open_:end]


def chunk_loop(fn: ca.Function, name: str, uniform: tuple[int, ...]) -> str | None:
    """C source of ``static void name(long long c, const double* const* in, const double* const* uni,
    double* const* out)``: ``fn`` on ``c`` elements, inputs in SoA arrays.

    ``in`` lists the arrays of the non-uniform inputs' elements in order (input k element i), ``uni``
    the uniform inputs (one pointer each), ``out`` the output elements' arrays. None when the
    generated body has a form this rewrite does not know (the caller keeps the scalar path).
    """
    if any(not fn.sparsity_in(k).is_dense() for k in range(fn.n_in())) or \
            any(not fn.sparsity_out(k).is_dense() for k in range(fn.n_out())):
        return None
    body = _body(fn)
    if body is None:
        return None
    body = body.replace("casadi_sq(", "ff_simd_sq(")
    body = _ARG.sub(lambda m: (f"uni{m.group(1)}[{m.group(2)}]" if int(m.group(1)) in uniform
                               else f"in{m.group(1)}_{m.group(2)}[u]"), body)
    body = _RES.sub(lambda m: f"out{m.group(1)}_{m.group(2)}[u]=", body)
    if not all(_plain(line) for line in body.splitlines()):
        return None
    decl = ["static void " + name + "(long long c, const double* const* in, const double* const* uni, "
            "double* const* out) {"]
    q = 0
    for k in range(fn.n_in()):
        if k in uniform:
            decl.append(f"  const double* restrict uni{k} = uni[{uniform.index(k)}];")
            continue
        for i in range(fn.nnz_in(k)):
            decl.append(f"  const double* restrict in{k}_{i} = in[{q}];")
            q += 1
    q = 0
    for k in range(fn.n_out()):
        for i in range(fn.nnz_out(k)):
            decl.append(f"  double* restrict out{k}_{i} = out[{q}];")
            q += 1
    decl.append("#pragma omp simd\n  for (long long u = 0; u < c; ++u) {")
    return "\n".join(decl) + body + "  }\n}\n"


_FUNCS = "|".join((*VECTOR_MATHS, "sqrt", "fabs", "fmin", "fmax", "ff_simd_sq"))
_OPERAND = re.compile(r"\b(in\d+_\d+\[u\]|uni\d+\[\d+\]|a\d+|(" + _FUNCS + r")(?=\())|"
                      r"\b\d+\.\d*(e[-+]\d+)?|\b\d+\b")
_LINE = re.compile(r"^\s*(casadi_real (a\d+, )*a\d+;|(a\d+|out\d+_\d+\[u\])=(?P<rhs>.*);|)\s*$")


def _plain(line: str) -> bool:
    """A declaration of the scalars or an assignment of arithmetic on scalars, element reads and the
    known maths functions (no pointers, no CasADi helpers, no conditionals)."""
    m = _LINE.match(line)
    if m is None:
        return False
    rest = _OPERAND.sub(" ", m.group("rhs") or "")
    return re.fullmatch(r"[-+*/(), ]*", rest) is not None


def simd_declarations() -> str:
    """``#pragma omp declare simd`` for glibc's vector maths (math.h declares them only under
    -ffast-math) and the inline square the rewritten bodies use."""
    out = [f"#pragma omp declare simd notinbranch\ndouble {f}(double);" for f in VECTOR_MATHS if f not in ("atan2", "pow")]
    out += [f"#pragma omp declare simd notinbranch\ndouble {f}(double, double);" for f in ("atan2", "pow")]
    out.append("static inline double ff_simd_sq(double x) { return x * x; }")
    return "\n".join(out) + "\n"


def cpu_tag() -> str:
    """The host CPU's identity (model name and feature flags), part of the vectorised library's cache
    key: a cache copied to another machine never loads code built for a wider instruction set."""
    import hashlib
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            info = [ln for ln in fh.read().splitlines() if ln.startswith(("model name", "flags"))][:2]
    except OSError:
        import platform
        info = [platform.processor(), platform.machine()]
    return hashlib.sha256("\n".join(info).encode()).hexdigest()[:16]
