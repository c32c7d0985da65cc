"""The bad-input corpus: malformed or extreme inputs for every subcommand, each with what its refusal must name.

A :class:`Case` is data: the command line (``{d}`` stands for the case's scratch folder), the files to create
there, and the strings the one-line message must contain (the file or flag, and the field). Every case must
end with exit code 2, one line on stderr, no traceback and no file left behind. ``CASES`` is built by the
generators below and those of the oracle subcommands in ``tests/bad_inputs_oracle.py`` (traces, NPZ,
STATE.json, output paths and flags of check / eval / golden / codegen); ``tests/flexflock/test_bad_input.py``
runs them (and adds Hypothesis-generated ones).
"""
from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field

from flexflock_ref.scenario import toml_value  # the scenario writer's own value syntax
from tests.paths import DATA

#: a valid small scenario (static complete graph of three agents) that the cases break one key at a time
BASE = {
    "scenario": {"name": "bad_input_base"},
    "model": {"field": "cubic", "policy": "asp", "potential": "quadratic", "d_nom": 2.0, "lambda": 1.0,
              "k_f": 1.0},
    "graph": {"kind": "complete"},
    "initial": {"x": [0.0, 3.0, 0.5], "y": [0.0, 0.5, 3.0], "theta": [0.0, 1.0, 2.0]},
    "run": {"t_end": 1.0, "samples": 11},
}


@dataclass(frozen=True)
class Case:
    id: str
    category: str
    argv: tuple
    files: dict = field(default_factory=dict)  # name -> bytes
    names: tuple = ()  # substrings the message must contain
    timeout: float = 30.0


def toml(d: dict, raw: dict | None = None) -> bytes:
    """TOML text of ``d``; ``raw`` maps 'section.key' to literal TOML text (for values JSON cannot express)."""
    raw = dict(raw or {})
    lines = []
    for sec, body in d.items():
        lines.append(f"[{sec}]")
        for k, v in body.items():
            lit = raw.pop(f"{sec}.{k}", None)
            lines.append(f"{k} = {lit if lit is not None else toml_value(v)}")
        for rk in [r for r in raw if r.startswith(sec + ".")]:
            lines.append(f"{rk.split('.', 1)[1]} = {raw.pop(rk)}")
        lines.append("")
    for rk, lit in raw.items():  # sections not in d
        sec, k = rk.split(".", 1)
        lines += [f"[{sec}]", f"{k} = {lit}", ""]
    return "\n".join(lines).encode()


def _with(key: str, value=None, *, drop: bool = False) -> dict:
    d = json.loads(json.dumps(BASE))
    sec, k = key.split(".", 1)
    if drop:
        d[sec].pop(k, None)
    else:
        d.setdefault(sec, {})[k] = value
    return d


HUGE_INT = "1" + "0" * 400
NUMBER_BAD = {"text": '"two"', "bool": "true", "list": "[1.0]", "table": "{ a = 1 }", "nan": "nan", "inf": "inf",
              "minus_inf": "-inf", "negative": "-1.0", "zero": "0.0", "huge_int": HUGE_INT, "overflow": "1e400",
              "huge": "1e300"}
POSITIVE_KEYS = ("model.d_nom", "model.lambda", "model.k_f", "model.r", "run.t_end", "run.rtol", "run.atol",
                 "run.collision_mu")
TEXT_KEYS = {"model.field": '"no_such_field("', "model.policy": '"bogus"', "model.potential": '"bogus"',
             "graph.kind": '"bogus"', "run.on_range_reached": '"bogus"', "run.method": '"rk99"',
             "run.join_d": '"later"', "scenario.name": "3", "scenario.description": "[1]"}


def scenario_cases(cmd=("simulate", "{d}/s.toml", "-o", "{d}/out.npz"), tag="simulate") -> list[Case]:
    out = []

    def add(cid, content: bytes, *names):
        out.append(Case(f"{tag}/{cid}", "scenario", tuple(cmd), {"s.toml": content}, ("s.toml", *names)))

    for key in POSITIVE_KEYS:
        for vid, lit in NUMBER_BAD.items():
            if key == "model.r" and vid in ("huge",):  # r = 1e300 is a legal (if useless) range: see limits
                continue
            add(f"{key}={vid}", toml(BASE, {key: lit}), key)
    for vid, lit in {"text": '"many"', "float": "1.5", "zero": "0", "one": "1", "negative": "-5",
                     "huge": "1000000000", "huge_int": HUGE_INT, "bool": "false"}.items():
        add(f"run.samples={vid}", toml(BASE, {"run.samples": lit}), "run.samples")
    for vid, lit in {"zero": "0.0", "one": "1.0", "negative": "-0.1", "nan": "nan", "text": '"x"'}.items():
        add(f"run.join_margin={vid}", toml(BASE, {"run.join_margin": lit}), "run.join_margin")
    for key, lit in TEXT_KEYS.items():
        add(f"{key}=bad", toml(BASE, {key: lit}), key)
        if key not in ("scenario.name", "run.join_d"):  # a number where text is expected (join_d takes one)
            add(f"{key}=number", toml(BASE, {key: "12"}), key)
    for vid, lit in {"nan": "nan", "inf": "inf", "huge_int": HUGE_INT}.items():
        add(f"run.join_d={vid}", toml(BASE, {"run.join_d": lit}), "run.join_d")
    # initial positions
    arrays = {"empty": "[]", "one": "[1.0]", "text": '["a", 1.0, 2.0]', "nan": "[nan, 0.0, 1.0]",
              "inf": "[inf, 0.0, 1.0]", "huge": "[1e300, 0.0, 1.0]", "huge_int": f"[{HUGE_INT}, 0, 1]",
              "nested": "[[1.0], [2.0], [3.0]]", "short": "[0.0, 1.0]", "long": "[0.0, 1.0, 2.0, 3.0]",
              "bool": "[true, false, true]", "scalar": "1.0", "table": "{ a = 1 }"}
    for key in ("initial.x", "initial.y", "initial.theta"):
        for vid, lit in arrays.items():
            if key == "initial.x" and vid in ("short", "long"):
                continue  # x sets N; y and theta must follow it
            add(f"{key}={vid}", toml(BASE, {key: lit}), key)
        add(f"{key}=missing", toml(_with(key, drop=True)), key)
    add("initial.x=too_many_agents", toml(BASE, {"initial.x": "[" + ", ".join(["0.0"] * 10001) + "]"}), "initial.x")
    add("initial=coinciding", toml(BASE, {"initial.x": "[0.0, 0.0, 1.0]", "initial.y": "[0.0, 0.0, 1.0]"}),
        "initial", "coinciding")
    for vid, lit in {"text": '"x"', "nan": "nan", "inf": "inf", "short": "[1.0]", "long": "[1.0, 2.0, 3.0, 4.0]",
                     "list_nan": "[1.0, nan, 2.0]", "huge_int": HUGE_INT}.items():
        add(f"initial.d={vid}", toml(BASE, {"initial.d": lit}), "initial.d")
    # random initial state
    rnd_base = {k: v for k, v in BASE["initial"].items() if k not in ("x", "y", "theta")}
    for vid, spec, fld in [
            ("missing_n", "{ seed = 1, box = [0.0, 5.0] }", "initial.random.n"),
            ("n_one", "{ n = 1, seed = 1, box = [0.0, 5.0] }", "initial.random.n"),
            ("n_huge", "{ n = 1000000000, seed = 1, box = [0.0, 5.0] }", "initial.random.n"),
            ("n_float", "{ n = 3.5, seed = 1, box = [0.0, 5.0] }", "initial.random.n"),
            ("seed_negative", "{ n = 3, seed = -1, box = [0.0, 5.0] }", "initial.random.seed"),
            ("seed_huge", f"{{ n = 3, seed = {HUGE_INT}, box = [0.0, 5.0] }}", "initial.random.seed"),
            ("box_empty", "{ n = 3, seed = 1, box = [5.0, 0.0] }", "initial.random.box"),
            ("box_nan", "{ n = 3, seed = 1, box = [nan, 1.0] }", "initial.random.box"),
            ("box_short", "{ n = 3, seed = 1, box = [1.0] }", "initial.random.box"),
            ("extra_key", "{ n = 3, seed = 1, box = [0.0, 5.0], spread = 2 }", "initial.random.spread")]:
        d = json.loads(json.dumps(BASE))
        d["initial"] = dict(rnd_base)
        add(f"initial.random={vid}", toml(d, {"initial.random": spec}), fld)
    add("initial.random+x", toml(BASE, {"initial.random": "{ n = 3, seed = 1, box = [0.0, 5.0] }"}), "initial.")
    # edge lists
    d = json.loads(json.dumps(BASE))
    d["graph"] = {"kind": "edges"}
    for vid, lit in {"self_loop": "[[0, 0]]", "out_of_range": "[[0, 5]]", "negative": "[[-1, 1]]",
                     "short": "[[0]]", "empty": "[]", "duplicate": "[[0, 1], [1, 0]]", "text": '[["a", 1]]',
                     "float": "[[0.5, 1]]", "flat": "[0, 1]", "huge_int": f"[[0, {HUGE_INT}]]"}.items():
        add(f"graph.edges={vid}", toml(d, {"graph.edges": lit}), "graph.edges")
    add("graph.edges=missing", toml(d), "graph.edges")
    add("graph.edges=not_edges_kind", toml(BASE, {"graph.edges": "[[0, 1]]"}), "graph.edges")
    d = json.loads(json.dumps(BASE))
    d["graph"] = {"kind": "radius"}
    add("model.r=missing_radius", toml(d), "model.r")
    d = json.loads(json.dumps(BASE))
    d["model"]["potential"] = "log_barrier"
    add("model.r=missing_barrier", toml(d), "model.r")
    d["model"]["r"] = 1.0
    add("model.r=edge_beyond_barrier", toml(d), "model.r")
    # structure
    add("section=unknown", toml(BASE, {"solver.kind": '"rk4"'}), "solver")
    for sec in ("scenario", "model", "graph", "initial", "run"):
        add(f"{sec}=unknown_key", toml(BASE, {f"{sec}.bogus_key": "1"}), f"{sec}.bogus_key")
    add("model=not_a_table", b"model = 3\n", "model")
    add("file=not_toml", b"[model\nfield = 'cubic'\n", "TOML")
    add("file=duplicate_key", b"[model]\nd_nom = 1.0\nd_nom = 2.0\n", "TOML")
    add("file=utf16", toml(BASE).decode().encode("utf-16"), "UTF")
    add("file=stray_byte", toml(BASE).replace(b"cubic", b"cub\xffic"), "UTF-8")
    add("file=nul", toml(BASE) + b"\x00\x00", "NUL")
    add("file=binary", bytes(range(256)) * 4, "s.toml")
    add("file=empty", b"", "initial.x")
    return out


#: field expressions that must be refused (model.field in a scenario and derive --field)
FIELD_BAD = {
    "import": "__import__('os').system('true')", "attribute": "x.__class__", "lambda": "(lambda: 1)()",
    "subscript": "x[0]", "string": "'x'", "keyword_call": "exp(x=1)", "unknown_name": "x + z",
    "unknown_call": "abs(x)", "arity": "exp(x, y)", "bitxor": "x^2", "compare": "x < y", "bool": "True * x",
    "complex_literal": "1j * x", "syntax": "x +", "empty": "   ", "div_zero": "x/0.0", "div_zero_int": "x/0",
    "log_zero": "log(0)*x", "log_negative": "log(-1)*x", "log_negative_mixed": "log(-1)*x - y**2",
    "sqrt_negative": "sqrt(-1)*x", "sqrt_x": "sqrt(x)", "inverse_x": "1/x", "inverse_r": "1/(x**2 + y**2)",
    "log_x": "log(x)", "half_power": "x**0.5", "tower": "9**9**9", "power_bomb": "2**64**2",
    "nested_powers": "((((x**64)**64)**64)**64)", "degree_bomb": "((x**8 + 1)**8 + 1)**8 + y",
    "overflow": "exp(exp(exp(x)))", "huge_constant": "1e300 * x**2", "huge_int": "1" + "0" * 400 + "*x",
    "deep": "exp(" * 40 + "x" + ")" * 40, "parens": "(" * 200 + "x" + ")" * 200 + " + y / 0", "long": "+".join(["x"] * 600), "many_nodes": "+".join(["x*y"] * 200),
    "nan_literal": "1e999 - 1e999 + x", "starred": "exp(*x)", "walrus": "(a := x)", "dict": "{x: y}",
    "generator": "sum(x for x in y)", "conditional": "x if y else 1",
}


def field_cases() -> list[Case]:
    out = []
    for vid, text in FIELD_BAD.items():
        out.append(Case(f"derive/field={vid}", "field", ("derive", "--field", text, "--format", "json"), {},
                        ("--field",)))
        out.append(Case(f"simulate/model.field={vid}", "field", ("simulate", "{d}/s.toml", "-o", "{d}/o.npz"),
                        {"s.toml": toml(_with("model.field", text))}, ("s.toml", "model.field")))
    return out


def flag_cases() -> list[Case]:
    out = []
    sim = ("simulate", "paper_static_asp_cubic", "-o", "{d}/o.npz")
    for flag, vals in {"--t-end": ["0", "-1", "nan", "inf", "1e300", "abc"],
                       "--samples": ["0", "1", "-5", "1000000000", "abc", "2.5"],
                       "--rtol": ["0", "-1e-3", "1", "nan", "inf", "1e300", "x"],
                       "--atol": ["0", "-1e-3", "1", "nan", "inf", "x"]}.items():
        for v in vals:
            out.append(Case(f"simulate/{flag}={v}", "flag", (*sim, flag, v), {}, (flag,)))
    out.append(Case("simulate/unknown_flag", "flag", (*sim, "--bogus"), {}, ("--bogus",)))
    out.append(Case("simulate/missing_output", "flag", ("simulate", "paper_static_asp_cubic"), {}, ("-o",)))
    out.append(Case("simulate/no_such_scenario", "flag", ("simulate", "{d}/nope.toml", "-o", "{d}/o.npz"), {},
                    ("nope.toml",)))
    out.append(Case("simulate/scenario_is_dir", "flag", ("simulate", "{d}", "-o", "{d}/o.npz"), {}, ("",)))
    out.append(Case("scenarios/unknown", "flag", ("scenarios", "--toml", "no_such_scenario"), {},
                    ("no_such_scenario",)))
    out.append(Case("cache/traversal", "flag", ("cache", "--clear", "../.."), {}, ("namespace",)))
    out.append(Case("cache/slash", "flag", ("cache", "--clear", "a/b"), {}, ("namespace",)))
    out.append(Case("top/unknown_command", "flag", ("bogus",), {}, ("bogus",)))
    return out


def output_cases() -> list[Case]:
    sim = ("simulate", "paper_static_asp_cubic")
    return [
        Case("simulate/-o=dir", "output", (*sim, "-o", "{d}/outdir"), {"outdir/keep": b""}, ("-o",)),
        Case("simulate/-o=json", "output", (*sim, "-o", "{d}/x.json"), {}, ("-o", ".npz")),
        Case("simulate/-o=no_suffix", "output", (*sim, "-o", "{d}/x"), {}, ("-o",)),
        Case("simulate/-o=under_file", "output", (*sim, "-o", "{d}/f.txt/x.npz"), {"f.txt": b"x"}, ("-o",)),
        Case("simulate/--csv=dir", "output", (*sim, "-o", "{d}/x.npz", "--csv", "{d}/outdir"), {"outdir/keep": b""},
             ("--csv",)),
        Case("simulate/--csv=meta", "output", (*sim, "-o", "{d}/x.npz", "--csv", "{d}/x.json"), {}, ("--csv",)),
        Case("simulate/--csv=npz", "output", (*sim, "-o", "{d}/x.npz", "--csv", "{d}/x.npz"), {}, ("--csv",)),
    ]


def npz_bytes(members: dict[str, bytes], *, compress=zipfile.ZIP_STORED) -> bytes:
    import io
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=compress) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


# ---- proofs_numeric and reports subcommands: flags, witness records, ledgers, output locations ----------------
HUGE_SEED = "1" + "0" * 30
#: a claim checked by a falsification search and one checked on a trace (its record names the invariant)
SEARCH_CLAIM, TRACE_CLAIM = "thm2_V_nonincreasing_across", "thm2_V_nonincreasing_between"
#: outside the scratch folder, never created: a directory root cannot write into (refused before any work)
UNWRITABLE = "/proc/1"


def _pn_flag_values() -> dict:
    """subcommand -> (the rest of a valid command line, {flag: [bad values]})."""
    positive = ["0", "-1", "-1e-3", "nan", "inf", "-inf", "1e300", "abc"]
    seeds = ["-1", HUGE_SEED, "abc", "1.5", "1e3"]
    return {
        "feasibility": ((), {"--seed": seeds, "--starts": ["0", "-1", "1000000000", "100001", "abc"],
                             "--n": ["0", "1", "-3", "101", "100000", "2.5"], "--d-nom": positive,
                             "--field": ["no_such_field(", "log(x)", "x/0", "__import__('os')", "1j*x", "x^2", ""],
                             "--graph": ["bogus", "radius"]}),
        "stationary": ((), {"--lambda": positive, "--d-nom": ["0", "nan", "1e300"], "--k-f": ["0", "-inf", "x"],
                            "--r": ["0", "nan", "1e300"], "--radius": ["0", "-1", "nan"],
                            "--n": ["1", "101", "100000", "x"], "--starts": ["0", "1000000000"],
                            "--seed": seeds[:3], "--delta": ["0", "-0.1", "nan", "inf"],
                            "--max-points": ["0", "-1", "1001"], "--field": ["no_such_field(", "sqrt(x)"],
                            "--potential": ["bogus"], "--policy": ["bogus"], "--graph": ["edges"],
                            "--profile": ["bogus"]}),
        "falsify": (("--serial",), {"--budget": ["0", "-1", "1000000000", "1000001", "abc"],
                                    "--reps": ["0", "-1", "1000000000"], "--seed": seeds[:3],
                                    "--profile": ["bogus"], "--optimizer": ["bogus", "random"]}),
        "verify": ((), {"--claims": ["no_such_claim", ",", "", f"{SEARCH_CLAIM},{SEARCH_CLAIM}",
                                     f"{SEARCH_CLAIM},nope"],
                        "--seed": seeds, "--profile": ["bogus"],
                        "--scheduler": ["not-an-address", "host:0", "host:99999", "tcp://", "http://h:1",
                                        "a b:1", ":8786"]}),
        "derive": ((), {"--potential": ["bogus"], "--policy": ["bogus"], "--format": ["bogus"]}),
    }


def pn_flag_cases() -> list[Case]:
    """One bad value per flag of feasibility, stationary, falsify, verify and derive; the refusal names the flag."""
    out = []
    for cmd, (rest, flags) in _pn_flag_values().items():
        for flag, vals in flags.items():
            for v in vals:
                out.append(Case(f"{cmd}/{flag}={v or 'empty'}", "flag", (cmd, *rest, flag, v), {}, (flag,)))
        out.append(Case(f"{cmd}/unknown_flag", "flag", (cmd, "--bogus"), {}, ("--bogus",)))
    edges = {"empty": "", "self_loop": "0-0", "out_of_range": "0-9", "text": "a-b", "duplicate": "0-1,1-0",
             "three": "0-1-2", "negative": "-1-2", "trailing_comma": "0-1,", "exponent": "1e3-2",
             "unicode_digit": "\u0663-1", "huge": "0-" + "9" * 40, "too_many": ",".join(["0-1"] * 11)}
    for vid, text in edges.items():
        out.append(Case(f"feasibility/--edges={vid}", "flag", ("feasibility", "--graph", "edges", "--edges", text),
                        {}, ("--edges",)))
    out += [
        Case("feasibility/--edges_without_graph", "flag", ("feasibility", "--edges", "0-1"), {}, ("--edges",)),
        Case("feasibility/--graph_edges_without_edges", "flag", ("feasibility", "--graph", "edges"), {}, ("--edges",)),
        Case("feasibility/--simulate_n3", "flag", ("feasibility", "--simulate", "--n", "3"), {}, ("--simulate",)),
        Case("feasibility/--simulate_edges", "flag", ("feasibility", "--simulate", "--graph", "edges", "--edges",
                                                       "0-1,1-2"), {}, ("--simulate",)),
        Case("stationary/--radius_no_edge", "flag", ("stationary", "--graph", "radius", "--radius", "1e-9", "--n", "3",
                                                      "4"), {}, ("--radius",)),
        Case("stationary/--n_twice", "flag", ("stationary", "--n", "4", "4"), {}, ("--n",)),
        Case("stationary/--n_too_many", "flag", ("stationary", "--n", *map(str, range(2, 104))), {}, ("--n",)),
        Case("falsify/unknown_claim", "flag", ("falsify", "no_such_claim", "--serial"), {}, ("CLAIM",)),
        Case("falsify/trace_claim", "flag", ("falsify", TRACE_CLAIM, "--serial"), {}, ("CLAIM",)),
        Case("falsify/claim_twice", "flag", ("falsify", SEARCH_CLAIM, SEARCH_CLAIM, "--serial"), {}, ("CLAIM",)),
        Case("falsify/total_budget", "flag", ("falsify", "--serial", "--budget", "100000", "--reps", "100"), {},
             ("--budget", "max_budget")),
        Case("falsify/total_reps", "flag", ("falsify", "--serial", "--reps", "1000000"), {}, ("--reps",)),
        Case("falsify/serial_and_scheduler", "flag", ("falsify", "--serial", "--scheduler", "tcp://127.0.0.1:8786"),
             {}, ("--scheduler",)),
        Case("replay/missing_witness", "flag", ("replay",), {}, ("witness",)),
        Case("report/missing_ledger", "flag", ("report",), {}, ("ledger",)),
        Case("derive/--json_with_latex", "flag", ("derive", "--format", "latex", "--json"), {}, ("--json",)),
        # a flag the run would ignore is refused rather than silently dropped
        Case("stationary/--profile_with_--lambda", "flag", ("stationary", "--profile", "quick", "--lambda", "0.5"), {},
             ("--lambda",)),
        Case("stationary/--profile_with_--n", "flag", ("stationary", "--profile", "quick", "--n", "4"), {}, ("--n",)),
        Case("stationary/--profile_with_--field", "flag", ("stationary", "--profile", "full", "--field", "quadratic"),
             {}, ("--field",)),
        Case("verify/--scheduler_without_campaigns", "flag", ("verify", "--no-campaigns", "--scheduler", "h:8786"), {},
             ("--scheduler",)),
        # control characters in a value or a file name are shown escaped: the message stays one line
        Case("feasibility/--field=newline", "flag", ("feasibility", "--field", "x\n+"), {}, ("--field",)),
        Case("verify/--claims=newline", "flag", ("verify", "--claims", "a\nb"), {}, ("--claims", "a\\nb")),
        Case("replay/path=newline", "file", ("replay", "{d}/no\nsuch.json"), {}, ("no\\nsuch.json",)),
        Case("stationary/--out=newline_file", "output", ("stationary", "--out", "{d}/f\n.txt"), {"f\n.txt": b"x"},
             ("--out", "f\\n.txt")),
        # --json takes an optional path: a claim right after it is read as the path and refused as one
        Case("falsify/--json_then_claim", "flag", ("falsify", "--serial", "--json", SEARCH_CLAIM), {},
             ("--json", ".json")),
    ]
    for v in ("not-an-address", "h:70000", "ftp://h:1"):
        out.append(Case(f"falsify/--scheduler={v}", "flag", ("falsify", "--scheduler", v), {}, ("--scheduler",)))
    return out


def pn_output_cases() -> list[Case]:
    """Output locations refused before any work: a folder where a file goes, a file where a folder goes, a wrong
    suffix, a parent that is a file, a parent that cannot be written."""
    dirs = {"verify": ("verify", "--out"), "stationary": ("stationary", "--out"),
            "falsify": ("falsify", "--serial", "--out"), "report": ("report", "{d}/l.json", "--out")}
    jsons = {"verify": ("verify",), "feasibility": ("feasibility",), "stationary": ("stationary",),
             "falsify": ("falsify", "--serial"), "replay": ("replay", "{d}/w.json"), "derive": ("derive",)}
    ledger = {"l.json": b"{}"}
    out = []
    for cmd, argv in dirs.items():
        short = tuple("-o" if a == "--out" else a for a in argv)
        out += [Case(f"{cmd}/--out=file", "output", (*argv, "{d}/f.txt"), {"f.txt": b"x", **ledger}, ("--out",)),
                Case(f"{cmd}/-o=file", "output", (*short, "{d}/f.txt"), {"f.txt": b"x", **ledger}, ("--out",)),
                Case(f"{cmd}/--out=under_file", "output", (*argv, "{d}/f.txt/sub"), {"f.txt": b"x", **ledger},
                     ("--out", "not a directory")),
                Case(f"{cmd}/--out=unwritable", "output", (*argv, f"{UNWRITABLE}/out"), ledger,
                     ("--out", "not writable"))]
    for cmd, argv in jsons.items():
        files = {"w.json": b"{}"} if cmd == "replay" else {}
        out += [Case(f"{cmd}/--json=dir", "output", (*argv, "--json", "{d}/outdir"), {"outdir/keep": b"", **files},
                     ("--json", "directory")),
                Case(f"{cmd}/--json=suffix", "output", (*argv, "--json", "{d}/x.txt"), files, ("--json", ".json")),
                Case(f"{cmd}/--json=under_file", "output", (*argv, "--json", "{d}/f.txt/x.json"),
                     {"f.txt": b"x", **files}, ("--json",)),
                Case(f"{cmd}/--json=unwritable", "output", (*argv, "--json", f"{UNWRITABLE}/x.json"), files,
                     ("--json", "not writable")),
                Case(f"{cmd}/--json=trailing_slash", "output", (*argv, "--json", "{d}/new/"), files, ("--json",))]
    sim = ("simulate", "paper_static_asp_cubic")
    out += [Case("simulate/--out=dir", "output", (*sim, "--out", "{d}/outdir"), {"outdir/keep": b""}, ("-o",)),
            Case("simulate/--output=json", "output", (*sim, "--output", "{d}/x.json"), {}, ("-o", ".npz"))]
    return out


def _witness(**fields) -> bytes:
    rec = {"claim": SEARCH_CLAIM, "scenario_path": "s.toml"}
    rec.update(fields)
    return json.dumps({k: v for k, v in rec.items() if v is not None}).encode()


def witness_cases() -> list[Case]:
    """``replay WITNESS``: the record is read as data (UTF-8, size, depth, finite numbers) and its fields checked;
    the scenario it names is read by the scenario rules. The message names the file and the field."""
    ok_toml = toml(BASE)
    raw = {"not_json": b"{claim: 1", "truncated": _witness()[:25], "utf16": _witness().decode().encode("utf-16"),
           "stray_byte": _witness().replace(b"s.toml", b"s\xff.toml"), "nul": _witness() + b"\x00",
           "empty": b"", "array": b"[1, 2]", "string": b'"s.toml"', "number": b"3",
           "nan": b'{"claim": "x", "scenario_path": "s.toml", "value": NaN}',
           "infinity": b'{"claim": "x", "scenario_path": "s.toml", "value": -Infinity}',
           "deep": b'{"a": ' + b"[" * 5000 + b"]" * 5000 + b"}",
           "huge_int": b'{"scenario_path": "s.toml", "n": ' + HUGE_INT.encode() + b"}",
           "binary": bytes(range(256)) * 4}
    out = [Case(f"replay/witness={vid}", "file", ("replay", "{d}/w.json"), {"w.json": data, "s.toml": ok_toml},
                ("w.json",)) for vid, data in raw.items()]
    fields = {"scenario_path=missing": (_witness(scenario_path=None), "scenario_path"),
              "scenario_path=number": (_witness(scenario_path=3), "scenario_path"),
              "scenario_path=empty": (_witness(scenario_path=""), "scenario_path"),
              "scenario_path=list": (_witness(scenario_path=["s.toml"]), "scenario_path"),
              "scenario_path=no_file": (_witness(scenario_path="nope.toml"), "scenario_path"),
              "claim=number": (_witness(claim=7), "claim"), "claim=unknown": (_witness(claim="no_such"), "claim"),
              "claim=missing": (_witness(claim=None), "claim"), "claim=list": (_witness(claim=[SEARCH_CLAIM]), "claim"),
              "invariant=number": (_witness(claim=TRACE_CLAIM, invariant=3), "invariant"),
              "invariant=unknown": (_witness(claim=TRACE_CLAIM, invariant="no_such_check"), "invariant"),
              "invariant=missing": (_witness(claim=TRACE_CLAIM), "invariant"),
              "check=unknown": (_witness(claim=TRACE_CLAIM, check="eval('1')"), "invariant")}
    for vid, (data, fld) in fields.items():
        out.append(Case(f"replay/witness.{vid}", "file", ("replay", "{d}/w.json"), {"w.json": data, "s.toml": ok_toml},
                        ("w.json", fld)))
    # the scenario the record names is a scenario file like any other: its problems name it and the key
    for vid, (content, fld) in {"not_toml": (b"[model\n", "TOML"),
                                "lambda_nan": (toml(BASE, {"model.lambda": "nan"}), "model.lambda"),
                                "field_bad": (toml(_with("model.field", "log(x)")), "model.field"),
                                "utf16": (ok_toml.decode().encode("utf-16"), "UTF-16")}.items():
        out.append(Case(f"replay/witness_scenario={vid}", "file", ("replay", "{d}/w.json"),
                        {"w.json": _witness(), "s.toml": content}, ("s.toml", fld)))
    out += [
        Case("replay/no_such_file", "file", ("replay", "{d}/nope.json"), {}, ("nope.json",)),
        Case("replay/directory", "file", ("replay", "{d}/wdir"), {"wdir/keep": b""}, ("wdir",)),
        Case("replay/suffix", "file", ("replay", "{d}/w.txt"), {"w.txt": _witness()}, ("w.txt", ".json")),
        Case("replay/toml_without_claim", "file", ("replay", "{d}/s.toml"), {"s.toml": ok_toml}, ("s.toml", "claim")),
        Case("replay/toml_trace_claim", "file", ("replay", "{d}/s.toml", "--claim", TRACE_CLAIM),
             {"s.toml": ok_toml}, ("s.toml", "invariant")),
        Case("replay/toml_bad", "file", ("replay", "{d}/s.toml", "--claim", SEARCH_CLAIM),
             {"s.toml": toml(BASE, {"run.samples": "0"})}, ("s.toml", "run.samples")),
        Case("replay/--claim=unknown", "flag", ("replay", "{d}/w.json", "--claim", "no_such_claim"),
             {"w.json": _witness(), "s.toml": ok_toml}, ("--claim",)),
    ]
    return out


def _ledger() -> dict:
    d = json.loads((DATA / "synthetic_ledger.json").read_text())
    d.pop("artifacts", None)  # its NPZ files are not in the scratch folder; artifacts are the report's own checks
    return d


def ledger_cases() -> list[Case]:
    """``report LEDGER.json``: read as data and checked against the ledger schema before anything is drawn; the
    message names the file and the field (a JSON path such as claims[0].results[0].verdict)."""
    base = _ledger()
    text = json.dumps(base).encode()
    out = []
    raw = {"not_json": b"{schema: 1", "truncated": text[: len(text) // 2], "truncated_end": text[:-1],
           "utf16": text.decode().encode("utf-16"), "stray_byte": text.replace(b"PROVED", b"PRO\xffVED", 1),
           "nul": text + b"\x00", "empty": b"", "array": b"[]", "number": b"1",
           "nan": text.replace(b'"PROVED": 1', b'"PROVED": NaN', 1),
           "deep": b'{"schema": ' + b"[" * 5000 + b"]" * 5000 + b"}",
           "huge_int": text.replace(b'"PROVED": 1', b'"PROVED": ' + HUGE_INT.encode(), 1)}
    for vid, data in raw.items():
        out.append(Case(f"report/ledger={vid}", "file", ("report", "{d}/l.json", "--out", "{d}/rep"), {"l.json": data},
                        ("l.json",)))

    def mutate(fn):
        d = json.loads(json.dumps(base))
        fn(d)
        return json.dumps(d).encode()

    def setter(path, value):
        def fn(d):
            obj = d
            for k in path[:-1]:
                obj = obj[k]
            if value is _DROP:
                del obj[path[-1]]
            else:
                obj[path[-1]] = value
        return fn
    muts = {"schema=missing": (("schema",), _DROP, "schema"), "schema=other": (("schema",), "flexflock-ledger/9", "schema"),
            "schema=number": (("schema",), 1, "schema"), "claims=missing": (("claims",), _DROP, "claims"),
            "claims=object": (("claims",), {}, "claims"), "summary=list": (("summary",), [], "summary"),
            "summary.PROVED=negative": (("summary", "PROVED"), -1, "summary.PROVED"),
            "summary.PROVED=text": (("summary", "PROVED"), "1", "summary.PROVED"),
            "manifest=missing": (("manifest",), _DROP, "manifest"),
            "claims[0]=string": (("claims", 0), "x", "claims[0]"),
            "claims[0].id=missing": (("claims", 0, "id"), _DROP, "claims[0].id"),
            "claims[0].id=number": (("claims", 0, "id"), 3, "claims[0].id"),
            "claims[0].results=object": (("claims", 0, "results"), {}, "claims[0].results"),
            "claims[0].results[0].verdict=bogus": (("claims", 0, "results", 0, "verdict"), "MAYBE",
                                                    "claims[0].results[0].verdict"),
            "claims[0].results[0].verdict=missing": (("claims", 0, "results", 0, "verdict"), _DROP,
                                                      "claims[0].results[0].verdict"),
            "equations=object": (("equations",), {}, "equations"),
            "findings[0]=number": (("findings",), [1], "findings[0]")}
    for vid, (path, value, fld) in muts.items():
        out.append(Case(f"report/ledger.{vid}", "file", ("report", "{d}/l.json", "--out", "{d}/rep"),
                        {"l.json": mutate(setter(path, value))}, ("l.json", fld)))
    dup = mutate(lambda d: d["claims"].append(d["claims"][0]))
    out += [Case("report/ledger.claims=duplicate_id", "file", ("report", "{d}/l.json", "-o", "{d}/rep"),
                 {"l.json": dup}, ("l.json", "id")),
            Case("report/no_such_ledger", "file", ("report", "{d}/nope.json", "-o", "{d}/rep"), {}, ("nope.json",)),
            Case("report/ledger=directory", "file", ("report", "{d}/ldir", "-o", "{d}/rep"), {"ldir/keep": b""},
                 ("ldir",))]
    return out


def bench_cases() -> list[Case]:
    """``report LEDGER --bench FILE``: the benchmark table (``bench_simulate.py --json``) is data; the message
    names the bench file and the field."""
    ledger = json.dumps(_ledger()).encode()
    good = {"schema": "flexflock-bench/1", "potential": "quadratic",
            "rows": [{"n": 100, "t_end": 10.0, "ref_wall": 0.6, "base_wall": 1.9},
                     {"n": 1000, "t_end": 10.0, "ref_wall": 5.6, "base_wall": None}]}

    def bad(fn):
        d = json.loads(json.dumps(good))
        fn(d)
        return json.dumps(d).encode()
    variants = {
        "not_json": (b"{rows: 1", ""), "empty": (b"", ""), "array": (b"[]", ""),
        "nan": (json.dumps(good).replace("0.6", "NaN").encode(), ""),
        "schema=other": (bad(lambda d: d.update(schema="flexflock-bench/9")), "schema"),
        "schema=missing": (bad(lambda d: d.pop("schema")), "schema"),
        "rows=missing": (bad(lambda d: d.pop("rows")), "rows"),
        "rows=empty": (bad(lambda d: d.update(rows=[])), "rows"),
        "rows=object": (bad(lambda d: d.update(rows={})), "rows"),
        "rows[0]=number": (bad(lambda d: d["rows"].__setitem__(0, 3)), "rows[0]"),
        "rows[0].n=missing": (bad(lambda d: d["rows"][0].pop("n")), "rows[0].n"),
        "rows[0].n=zero": (bad(lambda d: d["rows"][0].update(n=0)), "rows[0].n"),
        "rows[0].n=float": (bad(lambda d: d["rows"][0].update(n=100.5)), "rows[0].n"),
        "rows[0].n=bool": (bad(lambda d: d["rows"][0].update(n=True)), "rows[0].n"),
        "rows[0].ref_wall=missing": (bad(lambda d: d["rows"][0].pop("ref_wall")), "rows[0].ref_wall"),
        "rows[0].ref_wall=text": (bad(lambda d: d["rows"][0].update(ref_wall="fast")), "rows[0].ref_wall"),
        "rows[0].ref_wall=negative": (bad(lambda d: d["rows"][0].update(ref_wall=-1.0)), "rows[0].ref_wall"),
        "rows[1].base_wall=text": (bad(lambda d: d["rows"][1].update(base_wall="x")), "rows[1].base_wall"),
        "rows[0].t_end=zero": (bad(lambda d: d["rows"][0].update(t_end=0)), "rows[0].t_end"),
    }
    out = [Case(f"report/bench={vid}", "file", ("report", "{d}/l.json", "--bench", "{d}/b.json", "-o", "{d}/rep"),
                {"l.json": ledger, "b.json": data}, ("b.json",) + ((fld,) if fld else ()))
           for vid, (data, fld) in variants.items()]
    out.append(Case("report/bench=missing_file", "file", ("report", "{d}/l.json", "--bench", "{d}/nope.json", "-o",
                                                          "{d}/rep"), {"l.json": ledger}, ("nope.json",)))
    return out


_DROP = object()


def all_cases() -> list[Case]:
    from tests.bad_inputs_oracle import oracle_cases  # check / eval / golden / codegen (trace, NPZ, ...)
    cases = scenario_cases() + field_cases() + flag_cases() + output_cases() + oracle_cases()
    cases += pn_flag_cases() + pn_output_cases() + witness_cases() + ledger_cases() + bench_cases()
    ids = [c.id for c in cases]
    assert len(ids) == len(set(ids)), "duplicate case ids"
    return cases


CASES = all_cases()
