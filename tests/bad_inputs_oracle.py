"""Bad-input corpus of the oracle subcommands (check, eval, golden, codegen); included by ``bad_inputs.all_cases``.

Generators, one per category: :func:`trace_cases` (CSV traces), :func:`npz_cases` (NPZ traces),
:func:`state_cases` (STATE.json of ``eval``), :func:`oracle_output_cases` (output paths) and
:func:`oracle_flag_cases` (command-line values). Every case is a malformed or extreme input that must be
refused with exit code 2 and one line naming the file or flag and the field, before any work.
"""
from __future__ import annotations

import io
import json
import struct
import zipfile
import zlib

import numpy as np

from tests.bad_inputs import BASE, HUGE_INT, Case, toml

#: the built-in scenario the trace and state cases are checked against (N = 5, complete graph)
SCENARIO = "paper_static_asp_cubic"
N = 5
PAIRS = [(i, j) for i in range(N) for j in range(i + 1, N)]
CHECK = ("check", "{d}/tr.csv", "--scenario", SCENARIO)
CHECK_NPZ = ("check", "{d}/tr.npz", "--scenario", SCENARIO)
EVAL = ("eval", "--scenario", SCENARIO, "--state", "{d}/s.json")
#: an unwritable place even for root (os.access refuses writes to /proc/self)
UNWRITABLE = "/proc/self/flexflock_out"


# ---- CSV traces -----------------------------------------------------------------------------------------
def header(n=N, d_edges=()) -> list:
    return ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(n)] + [f"d_{i}_{j}" for i, j in d_edges]


def rows(T=6, n=N, d_edges=()) -> list:
    """A well-formed table of T samples (the values need not match the reference: refusals come first)."""
    return [[repr(0.1 * k)] + [repr(i + 0.01 * k) for i in range(n)] + [repr(0.5 * i - 0.02 * k) for i in range(n)]
            + [repr(0.3 * i) for i in range(n)] + [repr(2.0 + 0.01 * e) for e in range(len(d_edges))]
            for k in range(T)]


def csv(head=None, body=None, *, d_edges=(), comment="") -> bytes:
    head = header(d_edges=d_edges) if head is None else head
    body = rows(d_edges=d_edges) if body is None else body
    return (comment + "\n".join([",".join(head)] + [",".join(r) for r in body]) + "\n").encode()


VALID_CSV = csv()


def _cell(k: int, col: str, value: str, d_edges=()) -> bytes:
    """The valid trace with sample ``k`` of column ``col`` replaced by ``value``."""
    head = header(d_edges=d_edges)
    body = rows(d_edges=d_edges)
    body[k][head.index(col)] = value
    return csv(head, body)


#: cell texts that are not finite numbers, and the words the message uses
CELL_BAD = {"nan": "not finite", "NaN": "not finite", "inf": "not finite", "-Infinity": "not finite",
            "abc": "not a number", "": "not a number", "0x10": "not a number", "1e": "not a number",
            "--1": "not a number", "1_000": "not a number", "\u0661\u0662": "not a number", "1.0.0": "not a number",
            "true": "not a number", "1e400": "overflows", HUGE_INT: "overflows", "-" + HUGE_INT: "overflows"}


def trace_cases() -> list[Case]:
    out = []

    def add(cid, content: bytes, *names, argv=CHECK, name="tr.csv"):
        out.append(Case(f"check/csv/{cid}", "trace", argv, {name: content}, (name, *names)))

    for col, k in (("t", 2), ("x_0", 1), ("y_3", 4), ("theta_4", 5)):
        for vid, (text, word) in enumerate(CELL_BAD.items()):
            if col not in ("t", "x_0") and vid % 3:  # every bad text in two columns, a third of them elsewhere
                continue
            add(f"{col}={text[:12] or 'empty'}", _cell(k, col, text), f"column {col}", f"line {k + 2}", word)
    for col, value in (("x_0", "1e200"), ("y_2", "-1e13"), ("theta_1", "1e300"), ("t", "1e300"), ("t", "1e8"),
                       ("t", "-1.0")):
        k = 5 if col == "t" and value != "-1.0" else 0
        add(f"{col}=out_of_range_{value}", _cell(k, col, value), f"column {col}", "outside")
    add("d_0_1=nan_static_graph", _cell(3, "d_0_1", "nan", PAIRS), "column d_0_1", "not finite")
    add("d_1_2=huge", _cell(3, "d_1_2", "1e200", PAIRS), "column d_1_2", "outside")
    # the time column
    body = rows()
    body[3][0] = body[2][0]
    add("t=repeated", csv(body=body), "column t", "not increasing")
    body = rows()
    body[4][0] = "0.05"
    add("t=decreasing", csv(body=body), "column t", "not increasing")
    add("t=one_sample", csv(body=rows(1)), "column t", "sample")
    # encodings and bytes
    add("file=stray_byte", VALID_CSV.replace(b"0.01,", b"0.0\xff1,", 1), "UTF-8", "line 3")
    add("file=utf16_bom", VALID_CSV.decode().encode("utf-16"), "UTF-16")
    add("file=utf16_le", VALID_CSV.decode().encode("utf-16-le"), "NUL")
    add("file=latin1", VALID_CSV.decode().replace("theta_0", "th\u00e9ta_0").encode("latin-1"), "UTF-8")
    add("file=nul", VALID_CSV + b"\x00", "NUL")
    add("file=binary", bytes(range(1, 256)) * 8, "UTF-8")
    add("file=empty", b"", "empty")
    add("file=only_comments", b"# a comment\n\n# another\n", "no header")
    add("file=header_only", csv(body=[]), "no data rows")
    # ragged rows
    body = rows()
    body[2] = body[2][:-1]
    add("row=short", csv(body=body), "line 4", "fields")
    body = rows()
    body[3] = body[3] + ["1.0"]
    add("row=long", csv(body=body), "line 5", "fields")
    body = rows()
    body[1] = body[1][:3]
    add("row=truncated", csv(body=body), "line 3", "fields")
    add("row=cut_mid_file", VALID_CSV[: len(VALID_CSV) * 2 // 3], "fields")
    add("row=semicolons", VALID_CSV.replace(b",", b";"), "header")
    # the header
    h = header()
    h[1], h[2] = h[2], h[1]
    add("header=swapped", csv(h), "header", "column 2")
    add("header=four_agents", csv(header(4), rows(n=4)), "header", "agents")
    add("header=six_agents", csv(header(6), rows(n=6)), "header", "agents")
    add("header=missing_theta", csv(header()[:-1], [r[:-1] for r in rows()]), "header", "missing")
    add("header=extra_column", csv(header() + ["v_0"], [r + ["1.0"] for r in rows()]), "header", "v_0")
    add("header=d_not_in_graph", csv(header() + ["d_0_9"], [r + ["1.0"] for r in rows()]), "header", "d_0_9")
    add("header=d_self_loop", csv(header() + ["d_2_2"], [r + ["1.0"] for r in rows()]), "header", "d_2_2")
    add("header=d_unsorted", csv(header(d_edges=[(1, 2), (0, 1)]), rows(d_edges=[(1, 2), (0, 1)])),
        "header", "sorted")
    add("header=d_repeated", csv(header(d_edges=[(0, 1), (0, 1)]), rows(d_edges=[(0, 1), (0, 1)])),
        "header", "distinct")
    add("header=d_huge_index", csv(header() + [f"d_0_{HUGE_INT}"], [r + ["1.0"] for r in rows()]), "header")
    wide = 100_000
    add("header=too_many_columns", csv(header() + [f"c{k}" for k in range(wide)], [r + ["0"] * wide for r in rows(2)]),
        "header", "unexpected column")
    add("header=long_name", csv(["t" * 5000] + header()[1:]), "header", "column 1")
    # sizes: counted before any row is parsed
    many = (",".join(header()) + "\n" + "0\n" * 1_000_001).encode()
    add("rows=too_many", many, "rows", "1000001 samples")
    # files that are not there or not files
    out.append(Case("check/csv/file=missing", "trace", ("check", "{d}/nope.csv", "--scenario", SCENARIO), {},
                    ("nope.csv", "no such file")))
    out.append(Case("check/csv/file=directory", "trace", ("check", "{d}/tr", "--scenario", SCENARIO),
                    {"tr/keep": b""}, ("tr", "directory")))
    return out


# ---- NPZ traces -----------------------------------------------------------------------------------------
def npy(arr) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(arr), version=(1, 0), allow_pickle=False)
    return buf.getvalue()


def npy_header(descr: str, shape: tuple, version=(1, 0)) -> bytes:
    """A hand-written .npy header (for shapes and dtypes numpy would not write)."""
    d = "{'descr': %r, 'fortran_order': False, 'shape': %r, }" % (descr, shape)  # noqa: UP031
    pad = 64 - (10 + len(d) + 1) % 64
    body = (d + " " * pad + "\n").encode("latin-1")
    return b"\x93NUMPY" + bytes(version) + struct.pack("<H", len(body)) + body


def trace_arrays(T=6) -> dict:
    t = np.linspace(0.0, 0.5, T)
    k = np.arange(T)[:, None]
    return {"t": t, "x": np.arange(N) + 0.01 * k, "y": 0.5 * np.arange(N) - 0.02 * k, "theta": 0.3 * np.arange(N) + 0 * k}


def npz(members: dict, compress=zipfile.ZIP_STORED) -> bytes:
    """An NPZ of ``members`` (name -> array, or raw bytes for a member written as is)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=compress) as zf:
        for name, a in members.items():
            zf.writestr(name if "." in name else f"{name}.npy", a if isinstance(a, bytes) else npy(a))
    return buf.getvalue()


def _with(**kw) -> dict:
    arrs = trace_arrays()
    for k, v in kw.items():
        if v is None:
            arrs.pop(k)
        else:
            arrs[k] = v
    return arrs


def zeros_member(name: str, prefix: bytes, count: int, chunk: int = 2**20, *, crc: bool = True) -> tuple:
    """A deflated zip member: ``prefix`` then ``count`` x ``chunk`` zero bytes, about 1 KB per MiB on disk.

    Built without compressing the zeros: after a full flush deflate codes identical blocks identically, so
    one coded block is repeated. ``crc=False`` leaves the CRC at 0 (for a bomb: the refusal reads only the
    declared sizes, before inflating anything, so the CRC is never reached).
    """
    co = zlib.compressobj(9, zlib.DEFLATED, -15)
    head = co.compress(prefix) + co.flush(zlib.Z_FULL_FLUSH)
    zero = b"\0" * chunk
    block = co.compress(zero) + co.flush(zlib.Z_FULL_FLUSH)
    data = head + block * count + b"\x03\x00"  # an empty final block ends the stream
    value = 0
    if crc:
        value = zlib.crc32(prefix)
        for _ in range(count):
            value = zlib.crc32(zero, value)
    return name, 8, data, len(prefix) + count * chunk, value


def stored_member(name: str, payload: bytes) -> tuple:
    return name, 0, payload, len(payload), zlib.crc32(payload)


def raw_zip(members, *, flags: int = 0, version: int = 20) -> bytes:
    """A zip archive written byte by byte from ``(name, method, data, uncompressed size, crc)`` members
    (``flags``: the general-purpose bits, 1 = encrypted; ``version``: needed to extract, x 10)."""
    body, central = b"", b""
    for name, method, data, usize, crc in members:
        fname = name.encode()
        local = struct.pack("<IHHHHHIIIHH", 0x04034B50, version, flags, method, 0, 0x21, crc, len(data), usize,
                            len(fname), 0)
        central += struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, version, flags, method, 0, 0x21, crc, len(data),
                               usize, len(fname), 0, 0, 0, 0, 0, len(body)) + fname
        body += local + fname + data
    end = struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(members), len(members), len(central), len(body), 0)
    return body + central + end


def _stored(arrs: dict) -> list:
    return [stored_member(f"{k}.npy", npy(v)) for k, v in arrs.items()]


def _flip(data: bytes, member: str, where: float) -> bytes:
    """``data`` (a deflated NPZ) with one byte of ``member``'s compressed stream inverted."""
    zf = zipfile.ZipFile(io.BytesIO(data))
    info = zf.getinfo(member)
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    k = start + int(where * (info.compress_size - 1))
    return data[:k] + bytes([data[k] ^ 0xFF]) + data[k + 1:]


def npz_cases() -> list[Case]:
    out = []

    def add(cid, content: bytes, *names):
        out.append(Case(f"check/npz/{cid}", "trace_npz", CHECK_NPZ, {"tr.npz": content}, ("tr.npz", *names)))

    base = trace_arrays()
    x = base["x"]
    add("x=header_claims_huge_shape", npz(_with(x=npy_header("<f8", (10**12, N)) + x.tobytes())), "x", "shape")
    add("t=header_claims_huge_shape", npz(_with(t=npy_header("<f8", (2**40,)) + base["t"].tobytes())), "t", "shape")
    # zip bombs: declared sizes refused before inflating (2.5 GiB: above every NPZ; 1 GiB: above what a
    # trace of 5 agents can hold, though below the 2 GiB of any NPZ)
    others = _stored({k: v for k, v in base.items() if k != "x"})
    for size, label in ((5 * 2**29, "2.5GiB"), (2**30, "1GiB")):
        bomb = zeros_member("x.npy", npy_header("<f8", (size // 8 // N, N)), size // 2**20, crc=False)
        add(f"x=zip_bomb_{label}", raw_zip([*others, bomb]), "x.npy", "decompressed")
    good = npz(base, zipfile.ZIP_DEFLATED)
    for where in (0.3, 0.5, 0.9):
        add(f"x=flipped_deflate_byte_{where}", _flip(good, "x.npy", where), "x")
    add("t=flipped_deflate_byte", _flip(good, "t.npy", 0.5), "t")
    add("member=not_npy", npz({**base, "readme.txt": b"hello"}), "readme.txt", ".npy")
    add("member=pickle", npz({**base, "evil.pkl": b"\x80\x04K\x01."}), "evil.pkl")
    add("member=in_folder", npz({**{k: npy(v) for k, v in base.items()}, "sub/x.npy": npy(x)}), "sub/x.npy")
    add("member=hidden", npz({**base, ".x.npy": npy(x)}), ".x.npy")
    add("member=not_an_array", npz(_with(y=b"just some bytes, not an npy array")), "y")
    add("x=object_array", npz(_with(x=npy_header("|O", (6, N)) + b"\x80\x04N." * 30)), "x", "object")
    add("x=pickled_object_array", npz(_with(x=_pickled_object_npy())), "x", "object")
    add("x=npy_version_3", npz(_with(x=npy_header("<f8", (6, N), (3, 0)) + x.tobytes())), "x", "version")
    add("x=truncated_member", npz(_with(x=npy(x)[:-8])), "x", "truncated")
    plain = _stored(base)
    add("member=encrypted", raw_zip(plain, flags=1), "t", "encrypted")
    add("member=unknown_compression", raw_zip([(n, 99, d, u, c) for n, _, d, u, c in plain]), "t", "compression")
    add("file=zip_version_too_new", raw_zip(plain, version=235), "zip file version")
    add("file=truncated", good[: len(good) // 2], "zip")
    add("file=truncated_tail", good[:-10], "zip")
    add("file=not_zip", b"PK\x03\x04" + bytes(range(256)) * 3, "zip")
    add("file=text_named_npz", VALID_CSV, "zip")
    add("file=too_many_members", npz({**base, **{f"extra{k}": np.zeros(1) for k in range(70)}}), "members")
    add("theta=missing", npz(_with(theta=None)), "theta", "missing")
    add("y=strings", npz(_with(y=np.array([["a"] * N] * 6))), "y", "real number")
    add("y=complex", npz(_with(y=base["y"] + 1j)), "y", "real number")
    add("x=bool", npz(_with(x=np.ones((6, N), dtype=bool))), "x", "real number")
    add("x=one_dimensional", npz(_with(x=np.zeros(6))), "x", "dimensions")
    add("y=wrong_rows", npz(_with(y=np.zeros((7, N)))), "y", "rows")
    add("x=wrong_agents", npz(_with(x=np.zeros((6, N + 1)))), "x", "agents")
    add("array=unknown", npz(_with(secret=np.zeros(3))), "secret")
    add("d=without_edges", npz(_with(d=np.zeros((6, 1)))), "d", "together")
    add("edges=not_in_graph", npz(_with(d=np.zeros((6, 1)), edges=np.array([[0, 9]]))), "edges")
    add("edges=floats", npz(_with(d=np.zeros((6, 1)), edges=np.array([[0.0, 1.0]]))), "edges", "integer")
    add("edges=repeated", npz(_with(d=np.zeros((6, 2)), edges=np.array([[0, 1], [0, 1]]))), "edges", "repeated")
    add("d=wrong_shape", npz(_with(d=np.zeros((6, 2)), edges=np.array([[0, 1]]))), "d", "shape")
    add("active=wrong_shape", npz(_with(d=np.full((6, 1), 2.0), edges=np.array([[0, 1]]), active=np.ones(3, bool))),
        "active")
    add("x=nan", npz(_with(x=np.where(np.eye(6, N) > 0, np.nan, x))), "column x_0", "not finite")
    add("theta=inf", npz(_with(theta=np.full((6, N), np.inf))), "column theta_0", "not finite")
    add("y=huge", npz(_with(y=np.full((6, N), 1e200))), "column y_0", "outside")
    add("t=backwards", npz(_with(t=base["t"][::-1].copy())), "column t", "not increasing")
    add("t=last_1e300", npz(_with(t=np.array([0, 0.1, 0.2, 0.3, 0.4, 1e300]))), "column t", "outside")
    big = 1_000_001  # one sample more than LIMITS.max_samples = 101 x 9901; zeros deflated without being built
    add("t=too_many_samples", raw_zip([stored_member("t.npy", npy(np.arange(float(big)))),
                                       *[zeros_member(f"{q}.npy", npy_header("<f8", (big, N)), 101, 8 * N * 9901)
                                         for q in ("x", "y", "theta")]]), "array 't'", "samples")
    return out


def _pickled_object_npy() -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.array([object()] * 6, dtype=object), allow_pickle=True)
    return buf.getvalue()


# ---- STATE.json ------------------------------------------------------------------------------------------
#: a valid state of the N = 5 scenario (distinct cubic gradients: x distinct, y > 0 distinct)
STATE = {"format": "flexflock-state", "version": 1, "x": [0.0, 3.0, 0.5, 1.5, 2.0], "y": [0.1, 0.5, 3.0, 1.0, 2.0],
         "theta": [0.0, 1.0, 2.0, -1.0, 0.5]}


def state(**kw) -> bytes:
    s = json.loads(json.dumps(STATE))
    for k, v in kw.items():
        if v is None:
            s.pop(k)
        else:
            s[k] = v
    return json.dumps(s).encode()


def _raw(key: str, literal: str) -> bytes:
    """The valid state with the first entry of ``key`` replaced by literal JSON text (NaN, huge integers)."""
    s = json.dumps(STATE)
    head, tail = s.split(f'"{key}": [', 1)
    return (head + f'"{key}": [' + literal + tail[tail.index(","):]).encode()


#: a log-barrier scenario (N = 3, complete graph, r = 30: every initial mu is below it)
BARRIER = json.loads(json.dumps(BASE))
BARRIER["model"].update(potential="log_barrier", r=30.0)


def state_cases() -> list[Case]:
    out = []

    def add(cid, content: bytes, *names, argv=EVAL, extra=None):
        out.append(Case(f"eval/state/{cid}", "state", argv, {"s.json": content, **(extra or {})}, ("s.json", *names)))

    add("nesting=100000", b"[" * 100_000 + b"]" * 100_000, "nested")
    add("nesting=in_x", state(x=json.loads("[" * 40 + "1" + "]" * 40)), "nested")
    add("nesting=dict_100000", b'{"a":' * 100_000 + b"1" + b"}" * 100_000, "nested")
    for key in ("x", "y", "theta"):
        for lit in ("NaN", "Infinity", "-Infinity", HUGE_INT, "-" + HUGE_INT, "1e400", "-1e400", "1e200", "1e13",
                    '"1.0"', "true", "null", "[1.0]", "{}"):
            if key != "x" and lit in ('"1.0"', "null", "{}", "-1e400", "-" + HUGE_INT):
                continue
            add(f"{key}={lit[:12]}", _raw(key, lit), key)
    add("d=NaN", state(edges=[[0, 1]], d=[1.0]).replace(b"[1.0]", b"[NaN]"), "d")
    add("d=1e200", state(edges=[[0, 1]], d=[1e200]), "d[0]")
    add("d=huge_int", state(edges=[[0, 1]], d=[1.0]).replace(b"[1.0]", f"[{HUGE_INT}]".encode()), "d")
    add("version=huge_int", state().replace(b'"version": 1', f'"version": {HUGE_INT}'.encode()), "version")
    add("edges=huge_int", state(edges=[[0, 1]]).replace(b"[[0, 1]]", f"[[0, {HUGE_INT}]]".encode()), "edges")
    # shapes and lengths
    for key in ("x", "y", "theta"):
        add(f"{key}=scalar", state(**{key: 1.0}), key)
        add(f"{key}=missing", state(**{key: None}), key)
        add(f"{key}=nested", state(**{key: [[v] for v in STATE[key]]}), key)
    add("x=four_agents", state(x=STATE["x"][:4], y=STATE["y"][:4], theta=STATE["theta"][:4]), "x", "agents")
    add("x=one_agent", state(x=[0.0], y=[0.0], theta=[0.0]), "x", "agents")
    add("x=too_many_agents", state(x=[0.0] * 10_001, y=[0.0] * 10_001, theta=[0.0] * 10_001), "x", "agents")
    add("y=short", state(y=STATE["y"][:4]), "y", "entries")
    add("theta=long", state(theta=STATE["theta"] + [0.0]), "theta", "entries")
    add("d=without_edges", state(d=[2.0] * 10), "d", "edges")
    add("d=wrong_length", state(edges=[[0, 1], [1, 2]], d=[2.0]), "d", "entries")
    add("d=text", state(edges=[[0, 1]], d=["2"]), "d[0]")
    for vid, e in {"self_loop": [[0, 0]], "out_of_range": [[0, 5]], "negative": [[-1, 1]], "triple": [[0, 1, 2]],
                   "text": [["0", "1"]], "float": [[0.0, 1.0]], "bool": [[True, False]], "flat": [0, 1],
                   "null": [None]}.items():
        add(f"edges={vid}", state(edges=e), "edges")
    add("edges=duplicate", state(edges=[[0, 1], [1, 0]]), "edges", "twice")
    add("edges=more_than_pairs", state(edges=[[0, 1]] * 11), "edges", "pairs")
    add("edges=not_a_list", state(edges={"0": 1}), "edges")
    # keys and document
    add("key=unknown", state(velocity=[0.0] * 5), "velocity")
    add("key=missing_version", state(version=None), "version")
    add("version=2", state(version=2), "version")
    add("version=true", state(version=True), "version")
    add("version=text", state(version="1"), "version")
    add("format=wrong", state(format="flexflock-trace"), "format")
    add("format=huge", state(format="x" * 100_000), "format")
    add("document=list", b"[1, 2, 3]", "object")
    add("document=empty", b"", "JSON")
    add("document=not_json", b"{x: [0, 1]}", "JSON")
    add("document=trailing_comma", state()[:-1] + b",}", "JSON")
    add("document=utf16", state().decode().encode("utf-16"), "UTF-16")
    add("document=stray_byte", state().replace(b"theta", b"the\xfeta"), "UTF-8")
    add("document=nul", state() + b"\x00", "NUL")
    # states at which the closed loop is undefined (the field decides)
    add("agents=coinciding", state(x=[0.0, 0.0, 0.5, 1.5, 2.0], y=[0.1, 0.1, 3.0, 1.0, 2.0]), "x, y", "coinciding")
    add("agents=equal_cubic_gradients", state(x=[1.0, 1.0, 0.5, 1.5, 2.0], y=[1.0, -1.0, 3.0, 1.0, 2.0]), "x, y",
        "coinciding")
    add("agents=coinciding_on_listed_edge", state(x=[0.0, 0.0, 0.5, 1.5, 2.0], y=[0.1, 0.1, 3.0, 1.0, 2.0],
                                                  edges=[[1, 0]]), "edges", "coinciding")
    barrier = ("eval", "--scenario", "{d}/b.toml", "--state", "{d}/s.json")
    three = {"version": 1, "x": [0.0, 3.0, 0.5], "y": [0.0, 0.5, 3.0], "theta": [0.0, 1.0, 2.0]}
    far = dict(three, x=[0.0, 10.0, 0.5])
    add("barrier=edge_beyond_r", json.dumps(far).encode(), "x, y", "mu", argv=barrier, extra={"b.toml": toml(BARRIER)})
    add("barrier=listed_edge_beyond_r", json.dumps(dict(far, edges=[[0, 1]])).encode(), "edges", ">= r",
        argv=barrier, extra={"b.toml": toml(BARRIER)})
    add("barrier=mu_equals_r_far_out", json.dumps(dict(three, x=[0.0, 1e6, 0.5])).encode(), "x, y", "r =",
        argv=barrier, extra={"b.toml": toml(BARRIER)})
    out.append(Case("eval/state/file=missing", "state", ("eval", "--scenario", SCENARIO, "--state", "{d}/nope.json"),
                    {}, ("nope.json",)))
    out.append(Case("eval/state/file=directory", "state", ("eval", "--scenario", SCENARIO, "--state", "{d}/sd"),
                    {"sd/keep": b""}, ("sd", "directory")))
    return out


# ---- output paths ----------------------------------------------------------------------------------------
def oracle_output_cases() -> list[Case]:
    out = []
    ok_state = {"s.json": state()}
    ok_trace = {"tr.csv": VALID_CSV}

    def add(cid, argv, files, *names):
        out.append(Case(cid, "output", argv, files, names))

    add("eval/-o=dir", (*EVAL, "-o", "{d}/outdir"), {**ok_state, "outdir/keep": b""}, "-o", "directory")
    add("eval/-o=suffix", (*EVAL, "-o", "{d}/values.txt"), ok_state, "-o", ".json")
    add("eval/-o=trailing_slash", (*EVAL, "-o", "{d}/new/"), ok_state, "-o")
    add("eval/-o=under_file", (*EVAL, "-o", "{d}/f.txt/v.json"), {**ok_state, "f.txt": b"x"}, "-o", "not a directory")
    add("eval/-o=unwritable", (*EVAL, "-o", f"{UNWRITABLE}/v.json"), ok_state, "-o", "not writable")
    add("eval/-o=the_state", (*EVAL, "-o", "{d}/s.json"), ok_state, "-o", "--state")
    add("check/--json=dir", (*CHECK, "--json", "{d}/outdir"), {**ok_trace, "outdir/keep": b""}, "--json",
        "directory")
    add("check/--json=suffix", (*CHECK, "--json", "{d}/report.txt"), ok_trace, "--json", ".json")
    add("check/--json=under_file", (*CHECK, "--json", "{d}/f.txt/r.json"), {**ok_trace, "f.txt": b"x"}, "--json")
    add("check/--json=unwritable", (*CHECK, "--json", f"{UNWRITABLE}/r.json"), ok_trace, "--json", "not writable")
    add("check/--json=the_trace", ("check", "{d}/tr.json", "--scenario", SCENARIO, "--json", "{d}/tr.json"),
        {"tr.json": VALID_CSV}, "--json", "TRACE")
    add("check/--json=dir_advice_only", ("check", "--scenario", SCENARIO, "--advise-dt", "0.01", "--json",
                                         "{d}/outdir"), {"outdir/keep": b""}, "--json")
    for cmd, flag in (("codegen", "--c"), ("golden", "--out")):
        add(f"{cmd}/{flag}=file", (cmd, flag, "{d}/afile"), {"afile": b"x"}, flag, "not a directory")
        add(f"{cmd}/{flag}=under_file", (cmd, flag, "{d}/afile/sub"), {"afile": b"x"}, flag, "not a directory")
        add(f"{cmd}/{flag}=deep_under_file", (cmd, flag, "{d}/afile/a/b/c"), {"afile": b"x"}, flag)
        add(f"{cmd}/{flag}=unwritable", (cmd, flag, f"{UNWRITABLE}/dir"), {}, flag, "not writable")
        add(f"{cmd}/{flag}=missing", (cmd,), {}, flag)
    add("codegen/--scenario=unknown", ("codegen", "--c", "{d}/c", "--scenario", "no_such_scenario"), {},
        "no_such_scenario")
    add("codegen/--scenario=bad_toml", ("codegen", "--c", "{d}/c", "--scenario", "{d}/s.toml"),
        {"s.toml": toml(BASE, {"model.d_nom": "-1.0"})}, "s.toml", "model.d_nom")
    return out


# ---- command-line values ---------------------------------------------------------------------------------
FLAG_BAD = ("0", "-1", "nan", "inf", "-inf", "1e300", "1e-400", "abc")


def oracle_flag_cases() -> list[Case]:
    out = []
    ok_trace = {"tr.csv": VALID_CSV}

    def add(cid, argv, *names, files=ok_trace):
        out.append(Case(cid, "flag", argv, files, names))

    for flag in ("--rtol", "--atol", "--replay-tol"):
        for v in (*FLAG_BAD, "1", "2.5"):
            add(f"check/{flag}={v}", (*CHECK, flag, v), flag)
    for v in FLAG_BAD:
        add(f"check/--dt={v}", (*CHECK, "--scheme", "euler", "--dt", v), "--dt")
        add(f"check/--advise-dt={v}", ("check", "--scenario", SCENARIO, "--advise-dt", v), "--advise-dt")
        add(f"check/--horizon={v}", ("check", "--scenario", SCENARIO, "--advise-dt", "0.01", "--horizon", v),
            "--horizon")
    add("check/--advise-dt=2", ("check", "--scenario", SCENARIO, "--advise-dt", "2"), "--advise-dt")
    add("check/--dt=too_many_steps", (*CHECK, "--scheme", "euler", "--dt", "1e-9"), "--dt", "steps")
    add("check/--dt=without_scheme", (*CHECK, "--dt", "0.1"), "--dt", "--scheme")
    add("check/--dt=not_dividing", (*CHECK, "--scheme", "euler", "--dt", "0.03"), "tr.csv", "column t")
    add("check/--horizon=without_advise", (*CHECK, "--horizon", "5"), "--horizon")
    add("check/--scheme=bogus", (*CHECK, "--scheme", "rk99"), "--scheme")
    add("check/no_trace", ("check", "--scenario", SCENARIO), "TRACE")
    add("check/no_scenario", ("check", "{d}/tr.csv"), "--scenario")
    add("check/--scenario=unknown", ("check", "{d}/tr.csv", "--scenario", "no_such_scenario"), "no_such_scenario")
    add("check/--scenario=bad_toml", ("check", "{d}/tr.csv", "--scenario", "{d}/s.toml"), "s.toml", "run.t_end",
        files={**ok_trace, "s.toml": toml(BASE, {"run.t_end": "nan"})})
    add("check/unknown_flag", (*CHECK, "--bogus"), "--bogus")
    add("eval/no_state", ("eval", "--scenario", SCENARIO), "--state", files={})
    add("eval/no_scenario", ("eval", "--state", "{d}/s.json"), "--scenario", files={"s.json": state()})
    add("eval/--scenario=unknown", ("eval", "--scenario", "no_such_scenario", "--state", "{d}/s.json"),
        "no_such_scenario", files={"s.json": state()})
    add("eval/agents_differ_from_scenario", ("eval", "--scenario", "{d}/s.toml", "--state", "{d}/s.json"), "s.json",
        "agents", files={"s.json": state(), "s.toml": toml(BASE)})
    add("golden/unknown_flag", ("golden", "--out", "{d}/g", "--bogus"), "--bogus", files={})
    return out


def oracle_cases() -> list[Case]:
    return trace_cases() + npz_cases() + state_cases() + oracle_output_cases() + oracle_flag_cases()
