"""Ctrl-C and SIGTERM end a command at once: one line, exit 130 / 143, nothing further written, no child left.

:func:`handling` (used by the command line around one subcommand) installs handlers for SIGINT and SIGTERM.
A signal is acted on by a watchdog thread, not by unwinding the main thread: unwinding waits on every
``with`` block on the way out (a ``ThreadPoolExecutor`` joining a thread that waits on a Dask cluster; a
``LocalCluster`` closing its workers) and runs nothing while the main thread is inside a long C call (a
compiled integrator), which is how a Ctrl-C used to leave ``verify`` hanging. The interpreter's C-level
handler writes the signal number to a pipe (:func:`signal.set_wakeup_fd`) even while the main thread is in C;
the watchdog reads it and

1. marks the process interrupted, so that no atomic write commits from here on (:func:`committing`, held by
   :mod:`.atomic` around each rename, also makes a rename in progress finish before the exit);
2. stops, then kills every descendant process (the Dask nannies' workers and their compilers): stopped first,
   rescanned until no new one appears, so that none is spawned behind the scan and left orphaned;
3. runs the cleanups registered with :func:`on_interrupt` (:mod:`.atomic` removes the temporary files of the
   writes in progress and the files and folders this command created, except in the per-user cache, and puts
   back the previous content of the files it replaced), then removes the private temporary folders of this
   process and of the descendants it killed (:mod:`.tempdirs`: the copies of native libraries, the spawn
   wrapper);
4. prints ``flexflock CMD: interrupted; nothing written`` on stderr and ends the process with
   ``os._exit(128 + signum)`` (threads are not joined; the outputs of earlier runs were never touched). A
   command that keeps part of its output on purpose (``flexflock thresholds`` keeps its finished cases) names
   it with :func:`report_kept`, and the line then says what was kept:
   ``flexflock CMD: interrupted; kept PATH (3 of 10 cases finished); nothing else written``.

The Python-level handler only wakes the watchdog and then holds the main thread, so that it starts no new
work. Dask workers of a LocalCluster ignore SIGINT (:func:`dask_setup`, a worker preload), so a Ctrl-C at the
terminal, which reaches the whole process group, prints no traceback from them.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
from contextlib import contextmanager

from . import tempdirs

__all__ = ["active", "committing", "dask_setup", "handling", "interrupt_line", "interrupted", "on_exit",
           "on_interrupt", "report_kept", "spawn_with_sigint_ignored"]

#: signals handled, and the exit code of each (the shell's 128 + signal number)
SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: seconds the watchdog waits for a rename in progress before it ends the process anyway
COMMIT_GRACE_S = 2.0
#: seconds after which the main thread ends the process itself should the watchdog not have
LAST_RESORT_S = 10.0
#: rounds of stop-and-rescan of the descendants (a nanny may start a new worker while the scan runs)
SCAN_ROUNDS = 20
#: seconds to wait for the killed descendants to be gone, so that their private folders can be removed
KILLED_FOLDERS_WAIT_S = 0.5

#: the ``-W`` filter that silences the resource tracker's leak warning (it cleans up all the same)
_TRACKER_QUIET = "ignore:resource_tracker:UserWarning"

_STATE: dict = {"signum": None}
#: callables run by :func:`finish` after the descendants are gone (:func:`on_interrupt`)
_CLEANUPS: list = []
#: callables run when a :func:`handling` block ends without an interrupt (:func:`on_exit`)
_EXITS: list = []
#: callables naming what an interrupt keeps (:func:`report_kept`); cleared at the end of a :func:`handling` block
_KEPT: list = []
_COMMIT = threading.RLock()
_FINISH = threading.Lock()


def on_exit(fn) -> None:
    """Run ``fn()`` when a :func:`handling` block ends without an interrupt (normally or by an exception)."""
    if fn not in _EXITS:
        _EXITS.append(fn)


def on_interrupt(fn) -> None:
    """Run ``fn()`` when an interrupt ends the process (after the child processes are gone, before the exit)."""
    if fn not in _CLEANUPS:
        _CLEANUPS.append(fn)


def report_kept(fn) -> None:
    """``fn()`` names an output that an interrupt keeps on purpose (e.g. ``"out/th.json (3 of 10 cases
    finished)"``), or returns ``None`` while there is none: the interrupt's line then says what was kept instead
    of "nothing written". Called by the watchdog after the child processes are gone and the cleanups ran, so
    it sees the file as it stays; one that raises counts as ``None``. For the current :func:`handling` block."""
    if fn not in _KEPT:
        _KEPT.append(fn)


def interrupt_line(command: str) -> str:
    """The line an interrupt prints: what :func:`report_kept` names, or "nothing written"."""
    kept = []
    for fn in _KEPT:
        try:
            what = fn()
        except Exception:  # noqa: BLE001  (a broken description must not keep the process from ending)
            what = None
        if what:
            kept.append(str(what))
    if not kept:
        return f"{command}: interrupted; nothing written"
    return f"{command}: interrupted; kept {'; '.join(kept)}; nothing else written"


def active() -> bool:
    """True within a :func:`handling` block (the command line's run)."""
    return bool(_STATE.get("active"))


def interrupted() -> bool:
    """True once a handled signal has arrived (no atomic write commits after that)."""
    return _STATE["signum"] is not None


@contextmanager
def committing():
    """Held around the rename that publishes an output; yields False when the process is being interrupted
    (the caller then publishes nothing)."""
    with _COMMIT:
        yield not interrupted()


@contextmanager
def handling(command: str = "flexflock"):
    """Within this block SIGINT and SIGTERM end the process as described in the module docstring.

    Only the main thread can install handlers; elsewhere (or when ``signal.set_wakeup_fd`` is taken) the
    block changes nothing. The previous handlers are restored at the end of the block.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    r, w = os.pipe()
    os.set_blocking(w, False)
    try:
        old_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    except ValueError:
        os.close(r)
        os.close(w)
        yield
        return
    # a signal ignored by whoever started us stays ignored (a job started with ``&`` by a shell without job
    # control ignores SIGINT; that is the shell's decision)
    previous = {s: signal.signal(s, _python_handler(w)) for s in SIGNALS if signal.getsignal(s) is not signal.SIG_IGN}
    # the resource tracker (started later, inheriting the environment) would warn about the semaphores of the
    # workers an interrupt killed; it unlinks them all the same
    old_warnings = os.environ.get("PYTHONWARNINGS")
    os.environ["PYTHONWARNINGS"] = ",".join(f for f in (old_warnings, _TRACKER_QUIET) if f)
    stop = threading.Event()
    watchdog = threading.Thread(target=_watch, args=(r, command, stop), name="flexflock-interrupts", daemon=True)
    watchdog.start()
    _STATE["active"] = True
    try:
        yield
    finally:
        if not interrupted():
            for fn in _EXITS:
                fn()
        _STATE.pop("active", None)
        _KEPT.clear()
        _restore_spawn()
        if old_warnings is None:
            os.environ.pop("PYTHONWARNINGS", None)
        else:
            os.environ["PYTHONWARNINGS"] = old_warnings
        for s, h in previous.items():
            signal.signal(s, h)
        signal.set_wakeup_fd(old_fd)
        stop.set()
        os.write(w, b"\0")  # wakes the watchdog, which sees ``stop`` and ends
        watchdog.join(timeout=1.0)
        os.close(w)


def _python_handler(w: int):
    def handler(signum, frame):  # the C handler already wrote to the pipe; this runs once the main thread can
        _STATE["signum"] = _STATE["signum"] or signum
        try:
            os.write(w, bytes([signum]))
        except OSError:
            pass
        deadline = time.monotonic() + LAST_RESORT_S
        while time.monotonic() < deadline:  # hold the main thread: the watchdog ends the process
            time.sleep(0.5)
        os._exit(128 + signum)  # the watchdog did not (it cannot fail to, but a hang here is worse than this)
    return handler


def _watch(r: int, command: str, stop: threading.Event) -> None:
    try:
        while True:
            data = os.read(r, 64)
            if stop.is_set() or not data:
                return
            sig = next((b for b in data if b in SIGNALS), None)
            if sig is not None:
                finish(sig, command)
    finally:
        os.close(r)


def finish(signum: int, command: str = "flexflock") -> None:
    """End the process now for ``signum`` (see the module docstring); never returns."""
    _STATE["signum"] = _STATE["signum"] or signum
    with _FINISH:
        import logging
        logging.disable(logging.CRITICAL)  # a nanny seeing its worker die logs nothing now
        # a rename in progress completes, none starts (never released: the process ends here)
        _COMMIT.acquire(timeout=COMMIT_GRACE_S)
        killed = kill_descendants()
        for fn in _CLEANUPS:  # e.g. the temporary files of atomic writes in progress
            try:
                fn()
            except Exception:  # noqa: BLE001,S110  (ending the process matters more than one cleanup)
                pass
        _remove_private_folders(killed)
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass
        try:
            os.write(2, f"{interrupt_line(command)}\n".encode())
        except OSError:
            pass
        os._exit(128 + _STATE["signum"])


def _remove_private_folders(killed) -> None:
    """This process's private temporary folders and those of the descendants just killed (os._exit skips
    atexit, and a killed process removes nothing): :mod:`.tempdirs`."""
    deadline = time.monotonic() + KILLED_FOLDERS_WAIT_S
    try:
        tempdirs.remove_own()
        for kind in tempdirs.KINDS:
            tempdirs.sweep(kind, owners=killed, wait_s=max(0.0, deadline - time.monotonic()))
    except OSError:  # a folder left behind is swept by the next run; the exit must not wait on it
        pass


def descendants(pid: int | None = None) -> list[int]:
    """Process ids of every descendant of ``pid`` (default: this process), from ``/proc``."""
    root = os.getpid() if pid is None else pid
    children: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return []
    for d in entries:
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat", "rb") as fh:
                stat = fh.read()
        except OSError:
            continue  # gone meanwhile
        try:
            ppid = int(stat.rsplit(b")", 1)[1].split()[1])
        except (IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(d))
    out, stack = [], [root]
    while stack:
        for c in children.get(stack.pop(), ()):
            out.append(c)
            stack.append(c)
    return out


def _is_resource_tracker(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            return b"multiprocessing.resource_tracker" in fh.read()
    except OSError:
        return False


def kill_descendants() -> set[int]:
    """Stop every descendant (rescanning until no new one appears), then kill them all; returns their pids.

    multiprocessing's resource tracker is left alone: it ends by itself once this process and the workers
    are gone, unlinking the semaphores they left (killed, it would leave them in /dev/shm); its warning
    about them is silenced by :func:`handling` (``PYTHONWARNINGS``)."""
    stopped: set[int] = set()
    spared: set[int] = set()
    for _ in range(SCAN_ROUNDS):
        new = [p for p in descendants() if p not in stopped and p not in spared]
        spared.update(p for p in new if _is_resource_tracker(p))
        new = [p for p in new if p not in spared]
        if not new:
            break
        for p in new:
            _send(p, signal.SIGSTOP)
            stopped.add(p)
        time.sleep(0.02)
    for p in stopped:
        _send(p, signal.SIGKILL)
    return stopped


def _send(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


_WRAPPER: dict = {}


def spawn_with_sigint_ignored() -> None:
    """Until the end of the enclosing :func:`handling` block, the Python processes multiprocessing spawns (Dask
    nannies' workers, their restarts, process pools) start with SIGINT ignored (:func:`sigint_ignoring_executable`):
    a Ctrl-C to the process group then prints nothing from them, and the handler ends them. Outside a
    :func:`handling` block (nobody would end them) it does nothing. Idempotent; call it before starting them."""
    if not _STATE.get("active") or "spawn_exe" in _STATE:
        return
    from multiprocessing import spawn
    wrapper = sigint_ignoring_executable()
    if wrapper:
        _STATE["spawn_exe"] = spawn.get_executable()
        spawn.set_executable(wrapper)


def _restore_spawn() -> None:
    if "spawn_exe" in _STATE:
        from multiprocessing import spawn
        spawn.set_executable(_STATE.pop("spawn_exe"))


def sigint_ignoring_executable() -> str | None:
    """A Python executable for spawned worker processes that starts with SIGINT ignored, or ``None``.

    A Ctrl-C at the terminal reaches the whole process group; a worker still starting (importing Dask) when it
    arrives would print a KeyboardInterrupt traceback before any Python code of ours could run in it. A signal
    ignored at ``exec`` stays ignored (and Python then installs no SIGINT handler of its own), so the workers
    are started through a two-line shell wrapper (``trap '' INT; exec python``) in a private temporary folder;
    the command that started them ends them (:func:`kill_descendants`). Used by
    :func:`spawn_with_sigint_ignored`."""
    if "path" not in _WRAPPER:
        import shlex
        import shutil
        sh = shutil.which("sh")
        if sh is None:
            _WRAPPER["path"] = None
        else:
            path = os.path.join(tempdirs.private_folder("spawn"), "python")
            with open(path, "w") as fh:
                fh.write(f"#!{sh}\ntrap '' INT\nexec {shlex.quote(sys.executable)} \"$@\"\n")
            os.chmod(path, 0o700)
            _WRAPPER["path"] = path
    return _WRAPPER["path"]


def dask_setup(worker=None) -> None:
    """Dask worker preload (``distributed.worker.preload``): the worker ignores SIGINT, which a Ctrl-C at the
    terminal sends to the whole process group; the command that started it ends it."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
