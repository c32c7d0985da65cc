"""A real multi-process Dask cluster: `dask scheduler` + two `dask worker` processes on loopback.

`flexflock falsify --scheduler ADDRESS` must give the same campaign statistics and verdicts as the
serial run (random choices come from the campaign seed, not from where a task runs); so must the
Theorem-2 runs at scale (`proofs_numeric.sampling.scale.scale_verdicts(..., scheduler=ADDRESS)`).
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from tests.paths import ROOT

DASK = Path(sys.executable).with_name("dask")
CLAIM_ARGS = ["thm1_convergence", "--budget", "2", "--reps", "2", "--seed", "5", "--json"]
#: seconds allowed for the scheduler file to appear and both workers to register
STARTUP_TIMEOUT = 90.0


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _falsify(tmp: Path, extra: list[str], name: str) -> dict:
    out = subprocess.run([sys.executable, "-m", "flexflock", "falsify", *CLAIM_ARGS, *extra,
                          "--out", str(tmp / name)],
                         check=False, capture_output=True, text=True, env=_env(), cwd=tmp, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout)


def _comparable(summary: dict) -> dict:
    """What must not depend on where the simulations ran: statistics, witnesses, verdict kinds/summaries."""
    return {"statistics": summary["statistics"], "witnesses": sorted(summary["witnesses"]),
            "verdicts": [(v["claim_id"], v["kind"], v["evidence"]["summary"], v["evidence"]["samples"])
                         for v in summary["verdicts"]]}


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A `dask scheduler` and two `dask worker` processes on loopback; yields the scheduler's address."""
    if not (DASK.exists() or shutil.which("dask")):
        pytest.skip("dask command line not installed")
    dask = str(DASK) if DASK.exists() else shutil.which("dask")
    tmp_path = tmp_path_factory.mktemp("cluster")
    sched_file = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                       "--scheduler-file", str(sched_file)], env=_env(), cwd=tmp_path,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while not sched_file.exists():
            assert time.monotonic() < deadline, "dask scheduler did not start"
            assert procs[0].poll() is None, "dask scheduler exited"
            time.sleep(0.2)
        time.sleep(0.2)  # the file is written in one go, but give the writer a moment
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for k in range(2):
            procs.append(subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads", "1",
                                           "--no-dashboard", "--name", f"w{k}", "--local-directory",
                                           str(tmp_path / f"w{k}")], env=_env(), cwd=tmp_path,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                          start_new_session=True))
        with distributed.Client(address, timeout=STARTUP_TIMEOUT) as client:
            client.wait_for_workers(2, timeout=STARTUP_TIMEOUT)
            assert len(client.scheduler_info()["workers"]) == 2
        yield address
    finally:
        # killed, not asked to close: a graceful close of the nannies and their workers took ~8 s of an idle
        # core, and nothing here tests it; each process leads its own group, so a nanny's worker dies with it
        for p in reversed(procs):
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for p in procs:
            p.wait(timeout=20)


def _executed(address: str) -> dict:
    with distributed.Client(address, timeout=STARTUP_TIMEOUT) as client:
        return client.run(lambda dask_worker: dask_worker.state.executed_count)


@pytest.mark.slow
def test_falsify_on_a_two_worker_cluster_equals_the_serial_run(tmp_path, cluster):
    clustered = _falsify(tmp_path, ["--scheduler", cluster], "cluster")
    executed = _executed(cluster)   # the campaign's tasks really ran in the worker processes
    assert len(executed) == 2 and sum(executed.values()) > 0, executed
    serial = _falsify(tmp_path, ["--serial"], "serial")
    assert _comparable(clustered) == _comparable(serial)
    assert clustered["statistics"]["thm1_convergence"]["nelder-mead"]["sims"] > 0


def test_scale_runs_on_a_two_worker_cluster_equal_the_serial_run(tmp_path, cluster):
    """The Theorem-2 runs at scale go through their own tasks (proofs_numeric.sampling.scale): same verdicts, counts and
    run records (but wall times) on the cluster as in-process."""
    from dataclasses import replace

    from proofs_numeric.core.profiles import ScaleProfile, profile_named
    from proofs_numeric.ledger import strip_timings
    from proofs_numeric.sampling.scale import scale_verdicts
    settings = replace(profile_named("quick"), scale=ScaleProfile(((10, 2), (12, 1)), 2.0, 9))
    before = sum(_executed(cluster).values())
    on_cluster = scale_verdicts(settings, scheduler=cluster, out_dir=tmp_path / "c")
    assert sum(_executed(cluster).values()) >= before + 3   # one task per (N, seed), run by the workers
    serial = scale_verdicts(settings, serial=True, out_dir=tmp_path / "s")

    def comparable(vs):
        return [strip_timings({"manifest": {}, "v": [v.claim_id, v.params, v.kind.value, v.evidence.summary,
                                                       v.evidence.samples, v.evidence.details]})["v"] for v in vs]
    assert comparable(on_cluster) == comparable(serial)
    assert {v.params["n"] for v in on_cluster} == {10, 12}
