"""Faults lose nothing: Ctrl-C / SIGTERM in the middle of verify, falsify and simulate; a Dask worker killed in
the middle of a campaign; a full disk at the output path and under the cache.

Interrupts run the real command line in a subprocess of its own session, send the signal mid-run (to the
whole process group, as a terminal's Ctrl-C does, or to the command's process alone, as ``kill`` does) and
check: exit 130 (SIGINT) / 143 (SIGTERM) within seconds, exactly one line on stderr and no traceback from any
process, the earlier outputs byte for byte as they were and nothing else in the output folder (no temporary
file), and no process of the command's tree left alive.
"""
from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from flexflock_base.interrupts import descendants
from tests.paths import ROOT

#: seconds the command may take to end after the signal (the target is "within a few seconds")
EXIT_WITHIN_S = 10.0
INTERRUPTED = "interrupted; nothing written"


def _env(cache_dir: Path) -> dict:
    env = dict(os.environ)
    env["FLEXFLOCK_CACHE"] = str(cache_dir)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("PYTHONWARNINGS", None)
    return env


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] != b"Z"  # a zombie has ended
    except OSError:
        return False


def _tree(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))}


def _lattice(tmp_path: Path, n: int, t_end: float) -> Path:
    from flexflock_ref.families import lattice_scenario
    from flexflock_ref.scenario import scenario_to_toml
    path = tmp_path / f"lattice{n}.toml"
    path.write_text(scenario_to_toml(lattice_scenario(n, t_end=t_end)))
    return path


#: ``python -m flexflock ARGS`` with SIGINT handled as at a terminal, even when the test run itself was started
#: with SIGINT ignored (a background job of a shell without job control), which the command would respect
_AS_AT_A_TERMINAL = ("import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
                     "sys.argv[0] = 'flexflock'; runpy.run_module('flexflock', run_name='__main__', alter_sys=True)")


def _workers_up(pid: int) -> bool:
    """The LocalCluster's two worker processes (and multiprocessing's resource tracker) are running."""
    return len(descendants(pid)) >= 3


def _running_for(seconds: float):
    t0 = time.monotonic()
    return lambda pid: time.monotonic() - t0 >= seconds


def _interrupt(tmp_path, args, *, sig, group, ready, out: Path, settle: float = 1.0, ready_timeout: float = 300.0,
               cache: Path | None = None):
    """Run ``flexflock ARGS`` (on the cache ``cache``, default a new one in ``tmp_path``), wait until
    ``ready(pid)`` (then ``settle`` s more: mid-run), send ``sig``; return (exit code, stderr, the processes of
    its tree at the signal)."""
    before = _tree(out)
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "wb") as err:
        proc = subprocess.Popen([sys.executable, "-c", _AS_AT_A_TERMINAL, *args], stdout=subprocess.DEVNULL,
                                stderr=err, env=_env(cache or tmp_path / "cache"), cwd=tmp_path,
                                start_new_session=True)
    try:
        deadline = time.monotonic() + ready_timeout
        while not ready(proc.pid):
            assert proc.poll() is None, f"ended before the signal: {err_path.read_text()[-2000:]}"
            assert time.monotonic() < deadline, "never got ready"
            time.sleep(0.1)
        time.sleep(settle)
        tree = descendants(proc.pid)
        assert proc.poll() is None, "ended before the signal"
        (os.killpg if group else os.kill)(proc.pid, sig)
        t0 = time.monotonic()
        rc = proc.wait(timeout=EXIT_WITHIN_S + 60)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert took < EXIT_WITHIN_S, f"took {took:.1f} s to end"
    time.sleep(1.0)
    left = [p for p in tree if _alive(p)]
    for p in left:
        os.kill(p, signal.SIGKILL)
    assert not left, f"processes left alive after the exit: {left}"
    stderr = err_path.read_text(errors="replace")
    assert _tree(out) == before, "the output folder changed"
    return rc, stderr, tree


def _one_line(stderr: str, command: str) -> None:
    assert "Traceback" not in stderr, stderr[-3000:]
    assert stderr.strip().splitlines() == [f"flexflock {command}: {INTERRUPTED}"], stderr[-3000:]


@pytest.mark.parametrize("sig,group", [(signal.SIGINT, True), (signal.SIGTERM, False)],
                         ids=["ctrl-c-to-group", "sigterm-to-pid"])
def test_verify_interrupted_with_its_cluster(tmp_path, sig, group):
    out = tmp_path / "out"
    out.mkdir()
    (out / "ledger.json").write_text('{"old": "ledger"}\n')
    rc, stderr, tree = _interrupt(tmp_path, ["verify", "--profile", "quick", "--claims", "thm1_convergence",
                                             "--json", str(out / "ledger.json"), "-o", str(out), "--no-cache"],
                                  sig=sig, group=group, ready=_workers_up, out=out)
    assert rc == 128 + sig
    assert len(tree) >= 2  # the cluster's workers were there, and were ended
    _one_line(stderr, "verify")


def test_falsify_interrupted_with_its_cluster(tmp_path):
    out = tmp_path / "campaign"
    out.mkdir()
    (out / "campaign_quick.json").write_text("previous\n")
    rc, stderr, tree = _interrupt(tmp_path, ["falsify", "thm1_convergence", "--budget", "200", "--reps", "2",
                                             "-o", str(out)], sig=signal.SIGINT, group=True, ready=_workers_up,
                                  out=out)
    assert rc == 130 and len(tree) >= 2
    _one_line(stderr, "falsify")


def _compiling(pid: int) -> bool:
    """gcc runs under ``pid`` (the command waits on a compilation)."""
    return bool(_compilers(pid))


def _compilers(pid: int) -> list[int]:
    found = []
    for p in descendants(pid):
        try:
            with open(f"/proc/{p}/comm") as fh:
                if fh.read().strip() in ("gcc", "cc1", "as", "collect2", "ld"):
                    found.append(p)
        except OSError:
            pass
    return found


def _in_the_engines_library(pid: int) -> bool:
    """The engine's native library (its private copy, ``flexflock-lib-*/N_arkode_*.so`` or ``..._topology_*``)
    is loaded and no compilation runs: the run is in C."""
    try:
        with open(f"/proc/{pid}/maps") as fh:
            maps = fh.read()
    except OSError:
        return False
    loaded = any("flexflock-lib-" in line and ("_arkode_" in line or "_topology_" in line) for line in maps.splitlines())
    return loaded and not _compilers(pid)


def _run_cache_with_the_lattice_model(tmp_path: Path, *, libraries: bool) -> Path:
    """A cache for the lattice's run: the run's own (``libraries``: the engine's library is kept there, compiled
    by the first test that needs it), or a new one holding the run cache's lowered models only (nothing
    compiled: the command starts with gcc). Either way no sympy derivation precedes the compiled code."""
    from flexflock_base.cache import cache_root
    from tests.flexflock_base.test_cache_damage import with_lowered_models
    lattice_model = ("quadratic", "asp", "quadratic")
    if libraries:
        from flexflock_ref.models import model_of
        model_of(*lattice_model)  # lowered into the run's cache
        return cache_root()
    return with_lowered_models(tmp_path / "cache", lattice_model)


#: signal, to the group (a terminal's Ctrl-C) or the pid (kill), and the phase of the compiled run it hits
COMPILED_PHASES = {"sigterm-to-pid-while-gcc-runs": (signal.SIGTERM, False, False, _compiling),
                   "ctrl-c-to-group-inside-the-run": (signal.SIGINT, True, True, _in_the_engines_library)}


@pytest.mark.parametrize("phase", COMPILED_PHASES)
def test_simulate_interrupted_in_compiled_code(tmp_path, phase):
    """A compiled run ends at once, both while it waits on gcc (cold library cache: the signal to the command
    alone, which must end the compiler too) and with the main thread inside the engine's C code (Ctrl-C to the
    group). Each phase is waited for (gcc among the descendants / the library loaded), not guessed by time."""
    from flexflock_ref.native.build import native_available
    if not native_available():
        pytest.skip("no C compiler: the run has no compiled phase")
    sig, group, libraries, ready = COMPILED_PHASES[phase]
    cache = _run_cache_with_the_lattice_model(tmp_path, libraries=libraries)
    scen = _lattice(tmp_path, 100, t_end=500.0)
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.npz").write_bytes(b"previous run")
    rc, stderr, tree_at_signal = _interrupt(tmp_path, ["simulate", str(scen), "-o", str(out / "run.npz"),
                                                       "--csv", str(out / "run.csv")],
                                            sig=sig, group=group, ready=ready, out=out, cache=cache,
                                            settle=0.5 if libraries else 0.0)
    assert rc == 128 + sig
    _one_line(stderr, "simulate")
    if not libraries:
        assert tree_at_signal  # the compiler was among the processes ended (none is left: _interrupt)


# ---- a worker killed in the middle of a campaign -------------------------------------------------------------
distributed = pytest.importorskip("distributed")
from tests.proofs_numeric.sampling.test_dask_cluster import _comparable, cluster  # noqa: F401  (the fixture: a scheduler, two workers)

#: budget 8: the random search falsifies on its 8th simulation of rep 0, so a witness is verified on the cluster too
KILL_ARGS = ["thm1_convergence", "--budget", "8", "--reps", "2", "--seed", "5", "--json"]


@pytest.mark.slow
def test_a_worker_killed_mid_campaign_gives_the_serial_result(tmp_path, cluster):  # noqa: F811
    """A worker killed while it holds campaign tasks (scheduled on it, not yet gathered: their results die with
    it) changes nothing: the command ends normally with the serial run's statistics, witnesses and verdicts.
    Both commands run on this run's cache, like the cluster's workers: the lowered models are there (on a cache
    of their own each command derived them first, ~5 CPU s, nothing this test is about)."""
    env = _env(Path(os.environ["FLEXFLOCK_CACHE"]))
    with distributed.Client(cluster, timeout=60) as client:
        pids = client.run(os.getpid)  # worker address -> process id
        proc = subprocess.Popen([sys.executable, "-m", "flexflock", "falsify", *KILL_ARGS, "--scheduler", cluster,
                                 "--out", str(tmp_path / "cluster")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=env, cwd=tmp_path)
        deadline = time.monotonic() + 300
        busy = []
        while not busy:  # a worker holds campaign tasks: kill it in the middle of them
            assert proc.poll() is None, proc.stderr.read()[-2000:]
            assert time.monotonic() < deadline, "the campaign never reached the workers"
            busy = [w for w, tasks in client.processing().items() if tasks]
            time.sleep(0.05)
        time.sleep(0.2)
        os.kill(pids[busy[0]], signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr[-2000:]
    serial = subprocess.run([sys.executable, "-m", "flexflock", "falsify", *KILL_ARGS, "--serial",
                             "--out", str(tmp_path / "serial")], capture_output=True, text=True,
                            env=env, cwd=tmp_path, timeout=600, check=False)
    assert serial.returncode == 0, serial.stderr[-2000:]
    assert _comparable(json.loads(stdout)) == _comparable(json.loads(serial.stdout))
    assert json.loads(stdout)["witnesses"], "no witness: the comparison would not cover the witness jobs"


# ---- a full disk --------------------------------------------------------------------------------------------------
@contextmanager
def small_disk(where: Path, size_kb: int = 256, leave_kb: int = 8, before_filling=None):
    """A tmpfs of ``size_kb`` at ``where``, filled up to ``leave_kb`` free (after ``before_filling(where)``, if
    given, has put files there); yields True, or False where the machine does not allow mounting (the tests
    then inject ENOSPC instead)."""
    where.mkdir(parents=True, exist_ok=True)
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_kb}k", "tmpfs", str(where)],
                        capture_output=True, check=False).returncode == 0 if shutil.which("mount") else False
    try:
        if ok:
            if before_filling is not None:
                before_filling(where)
            fs = os.statvfs(where)
            (where / "filler").write_bytes(b"\0" * (fs.f_bavail * fs.f_frsize - leave_kb * 1024))
        yield ok
    finally:
        if ok:
            subprocess.run(["umount", "-l", str(where)], capture_output=True, check=False)


@contextmanager
def injected_enospc(monkeypatch, under: Path):
    """Every atomic write under ``under`` fails with ENOSPC (its temporary file is a link to /dev/full)."""
    from flexflock_base import atomic
    real = tempfile.mkstemp

    def mkstemp(*a, dir=None, **k):
        fd, tmp = real(*a, dir=dir, **k)
        if dir is not None and Path(dir).resolve().is_relative_to(under.resolve()):
            os.close(fd)
            os.unlink(tmp)
            os.symlink("/dev/full", tmp)
            fd = os.open(tmp, os.O_WRONLY)
        return fd, tmp

    monkeypatch.setattr(atomic.tempfile, "mkstemp", mkstemp)
    yield


def test_full_disk_at_the_output_path(tmp_path, monkeypatch, capsys):
    disk = tmp_path / "disk"
    with small_disk(disk) as mounted:
        (disk / "run.npz").write_bytes(b"previous run")
        before = _tree(disk)
        args = ["simulate", "paper_static_asp_cubic", "-o", str(disk / "run.npz"), "--csv", str(disk / "run.csv")]
        if mounted:
            res = subprocess.run([sys.executable, "-m", "flexflock", *args], capture_output=True, text=True,
                                 env=_env(tmp_path / "cache"), cwd=tmp_path, timeout=600, check=False)
            rc, err = res.returncode, res.stderr
        else:
            from flexflock.cli import main
            with injected_enospc(monkeypatch, disk):
                rc = main(args)
            err = capsys.readouterr().err
        assert rc == 1 and "Traceback" not in err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and os.strerror(errno.ENOSPC) in lines[0], err
        assert _tree(disk) == before  # nothing written, no temporary file left, the old output intact


@pytest.mark.slow
def test_full_disk_under_the_cache(tmp_path, monkeypatch, capsys):
    """The run finishes and says once that the cache cannot be written: JSON entries and compiled libraries."""
    from flexflock_base import cache
    from tests.flexflock_base.test_cache_damage import with_lowered_models
    disk = tmp_path / "disk"
    # the lattice's lowered model is there before the disk fills: the run below builds its libraries without
    # first deriving the model with sympy (which it cannot cache either)
    seed = lambda where: with_lowered_models(where / "cache", ("quadratic", "asp", "quadratic"))
    with small_disk(disk, before_filling=seed) as mounted:
        monkeypatch.setenv("FLEXFLOCK_CACHE", str(disk / "cache"))
        monkeypatch.setattr(cache, "_UNWRITABLE", [])
        with injected_enospc(monkeypatch, disk) if not mounted else _nothing():
            cache.put("ledger", cache.key("big"), {"payload": list(range(20000))})
            cache.put("equations", cache.key("small"), [1])
        err = capsys.readouterr().err
        assert err.count("cannot be written") == 1 and "Traceback" not in err, err
        assert cache.get("ledger", cache.key("big")) is None
        if mounted:  # a compiled run with a full cache: libraries built privately and used, not kept
            scen = _lattice(tmp_path, 45, t_end=0.2)
            res = subprocess.run([sys.executable, "-m", "flexflock", "simulate", str(scen), "-o",
                                  str(tmp_path / "run.npz")], capture_output=True, text=True,
                                 env=_env(disk / "cache"), cwd=tmp_path, timeout=600, check=False)
            assert res.returncode == 0, res.stderr[-2000:]
            assert "Traceback" not in res.stderr and res.stderr.count("cannot be written") == 1, res.stderr
            assert (tmp_path / "run.npz").stat().st_size > 0


@contextmanager
def _nothing():
    yield


def test_a_write_in_progress_at_the_signal_leaves_nothing(tmp_path):
    """Deterministic: the signal arrives while staged outputs are being written, after the run created and
    replaced other files; exit 143 at once, no temporary file, nothing of the run's own left, and what it
    replaced is back as it was."""
    code = f"""
import os, signal, sys, time
sys.path.insert(0, {str(ROOT)!r})
from pathlib import Path
from flexflock_base import cache
from flexflock_base.atomic import staged, write_text
from flexflock_base.interrupts import handling
out = Path({str(tmp_path / "out")!r})
with handling("flexflock test"):
    write_text(out / "witnesses" / "w1.json", "written by this run before the signal")
    write_text(out / "b.txt", "replaced by this run before the signal")
    write_text(out / "b.txt", "replaced twice")
    cache.put("ns", "entry", "kept: the cache is not an output")
    with staged(out / "a.txt", out / "meta.json") as tmps:
        tmps[0].write_text("new a")
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
        tmps[1].write_text("new meta")
print("not reached")
"""
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a")
    (out / "b.txt").write_text("old b")
    before = _tree(out)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False,
                         env=_env(tmp_path / "cache"))
    assert res.returncode == 143, res.stderr
    assert res.stderr == "flexflock test: interrupted; nothing written\n" and res.stdout == ""
    # what the run created is gone (its folder too); what it replaced has its previous content back (no
    # .prev link left); the staged set never appeared; the cache keeps what was stored
    assert _tree(out) == before
    from flexflock_base.cache import read_record
    assert read_record(tmp_path / "cache" / "ns" / "entry.json") == "kept: the cache is not an output"


def test_a_run_that_ends_normally_keeps_its_replacements_and_no_links(tmp_path):
    """Without an interrupt the replaced files keep their new content and the links to the old ones go."""
    from flexflock_base.atomic import write_text
    from flexflock_base.interrupts import handling
    (tmp_path / "b.txt").write_text("old b")
    with handling("flexflock test"):
        write_text(tmp_path / "b.txt", "new b")
        assert len(list(tmp_path.glob(".b.txt.*.prev"))) == 1  # the old content is held while the run lasts
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.txt"]
    assert (tmp_path / "b.txt").read_text() == "new b"


# ---- the last bad inputs ------------------------------------------------------------------------------------------
TOWERS = ["((((2**64)**64)**64)**64)**64*x**2 + y**2", "(2**64)**64*x", "2**(2**(2**(2**6)))*x", "(2**-64)**64*x",
          "exp(exp(exp(exp(10))))*x**2 + y**2", "cosh(cosh(cosh(30)))*x", "sinh(exp(exp(5)))*y",
          "(exp(20)*exp(20))**40*x", "(1e9*1e9*1e9*1e9)*x + y**2", "(pi**60)**60*x"]


@pytest.mark.parametrize("text", TOWERS)
def test_towers_of_constants_are_refused_before_they_are_computed(text):
    from analysis._parse import parse_field_expr
    from flexflock_base.errors import InputError
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="constant|exceeds"):
        parse_field_expr(text)
    assert time.perf_counter() - t0 < 5.0  # refused at once (a tower used to hang, or overflow in mpmath)


def test_bounded_constants_still_parse():
    from analysis._parse import parse_field_expr
    for text in ("x**2 + 2**20*y**2", "exp(3)*x**2 + y**2 + sin(pi/3)", "(1/3)**5*x**2 - 0.5**10*y**2",
                 "cosh(2)*x**2 + y**2"):
        parse_field_expr(text)


def test_a_tower_on_the_command_line_is_one_line_exit_2(tmp_path):
    res = subprocess.run([sys.executable, "-m", "flexflock", "derive", "--field", TOWERS[0]], capture_output=True,
                         text=True, env=_env(tmp_path / "cache"), timeout=120, check=False)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    (line,) = res.stderr.strip().splitlines()
    assert "--field" in line and "digits" in line


@pytest.mark.parametrize("spacing", [1e-300, 1e-12])
def test_a_trace_sampled_too_finely_is_refused(tmp_path, spacing):
    n = 5
    cols = ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(n)]
    rows = [",".join([repr(k * spacing)] + [f"{1.0 + i + 1e-3 * k:g}" for i in range(n)] + ["1.5"] * n
                     + ["0.1"] * n) for k in range(5)]
    trace = tmp_path / "trace.csv"
    trace.write_text("\n".join([",".join(cols), *rows]) + "\n")
    res = subprocess.run([sys.executable, "-m", "flexflock", "check", str(trace), "--scenario",
                          "paper_static_asp_cubic"], capture_output=True, text=True, env=_env(tmp_path / "cache"),
                         timeout=120, check=False)
    assert res.returncode == 2 and "Traceback" not in res.stderr and "Warning" not in res.stderr, res.stderr
    (line,) = res.stderr.strip().splitlines()
    assert "column t" in line and "apart" in line and str(trace) in line
