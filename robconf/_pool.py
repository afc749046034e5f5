"""A supervised pool of worker processes: per-task timeout, crash isolation, clean stop.

``batch`` runs the pipeline steps in-process in long-lived workers (each imports robconf's
modules once), but a log that hangs or crashes its worker must fail that log only. joblib's
loky pool fails the whole run when a worker dies, and cannot time out one task, so this small
pool supervises its workers itself:

- a worker is a forked process running :func:`_worker_loop`: it receives a task on a pipe,
  runs ``function(task)`` and sends the result back;
- the parent waits on every worker's pipe and process sentinel with the nearest deadline as
  timeout; a task past its deadline gets its worker killed (SIGKILL) and replaced, a worker
  that died (segfault, OOM kill) is replaced too; either way the task's result is
  ``on_failure(task, reason)``;
- SIGINT/SIGTERM in the parent stop every worker (no orphan goes on writing) and raise
  :class:`Interrupted` with the results finished so far;
- a parent killed outright (SIGKILL, OOM) takes its workers with it: each worker asks the
  kernel for SIGKILL when its parent dies (:func:`die_with_parent`).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

__all__ = ["Interrupted", "die_with_parent", "run_supervised"]

#: prctl(2) option: the signal this process gets when its parent ends (Linux)
_PR_SET_PDEATHSIG = 1
#: seconds between checks of the parent where the kernel cannot send the signal
_PARENT_POLL = 0.5


def die_with_parent(parent: int | None = None) -> None:
    """End this (forked) process when its parent process ``parent`` ends.

    A worker blocked on its task pipe never sees the parent's death (it inherited the
    parent's end of the pipe, so the pipe stays open), and would live on as an orphan. On
    Linux the kernel sends SIGKILL at the parent's death (``PR_SET_PDEATHSIG``); elsewhere, or
    when that fails, a daemon thread checks every :data:`_PARENT_POLL` s that the parent is
    still the same and ends the process when it is not. A parent already gone when this is
    called (it died during the fork) ends the process at once.
    """
    parent = os.getppid() if parent is None else parent
    armed = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes  # only here: the one system call robconf makes through libc

            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != parent:
        os._exit(1)
    if not armed:
        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(_PARENT_POLL)
            os._exit(1)

        threading.Thread(target=watch, name="robconf-parent-watch", daemon=True).start()


class Interrupted(Exception):
    """The parent received SIGINT or SIGTERM; ``results`` holds what finished (None elsewhere)."""

    def __init__(self, signum: int, results: list[Any]):
        super().__init__(f"interrupted by signal {signum}")
        self.signum = signum
        self.results = results


def _worker_loop(function: Callable[[Any], Any], conn: Connection, parent: int) -> None:
    # the parent handles interruption; a worker just dies with the pool, or with the parent
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        conn.send(function(task))


@dataclass
class _Worker:
    process: Any
    conn: Connection
    index: int | None = None
    deadline: float | None = None

    def stop(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.conn.close()


def run_supervised(
    function: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    workers: int,
    timeout: float | None,
    on_failure: Callable[[Any, str], Any],
    on_result: Callable[[int, Any], None] = lambda i, r: None,
    on_kill: Callable[[Any, int], None] = lambda task, pid: None,
) -> list[Any]:
    """Run ``function`` on every task in ``workers`` supervised processes.

    Parameters
    ----------
    function : callable
        Must not raise for a bad task (its result should say what went wrong).
    timeout : float or None
        Seconds one task may take.
    on_failure : callable
        ``on_failure(task, reason)`` gives the result of a task whose worker timed out or died.
    on_result : callable
        Called as each task finishes, with its index and result (progress).
    on_kill : callable
        ``on_kill(task, pid)`` after a worker running ``task`` was killed or died (clean-up of
        what that worker left, e.g. its work folder).

    Returns
    -------
    list
        The results in the order of ``tasks``.

    Raises
    ------
    Interrupted
        SIGINT or SIGTERM arrived; every worker was stopped first.
    """
    ctx = mp.get_context("fork")
    results: list[Any] = [None] * len(tasks)
    todo = list(range(len(tasks)))[::-1]
    pool: list[_Worker] = []

    def spawn() -> _Worker:
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker_loop, args=(function, child, os.getpid()), daemon=True)
        proc.start()
        child.close()
        return _Worker(proc, parent)

    def finish(worker: _Worker, index: int, result: Any) -> None:
        results[index] = result
        on_result(index, result)
        worker.index, worker.deadline = None, None

    def fail(worker: _Worker, reason: str) -> _Worker:
        index = worker.index
        pid = worker.process.pid
        worker.stop()
        if index is not None:
            on_kill(tasks[index], pid)
            finish(worker, index, on_failure(tasks[index], reason))
        return spawn()

    def interrupt(signum: int, frame: Any) -> None:
        raise Interrupted(signum, results)

    handlers = {}
    if mp.current_process().name == "MainProcess":
        try:
            handlers = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
        except ValueError:  # not the main thread: the caller handles signals
            handlers = {}
    try:
        pool = [spawn() for _ in range(max(1, min(workers, len(tasks))))]
        while todo or any(w.index is not None for w in pool):
            for w in pool:
                if w.index is None and todo:
                    w.index = todo.pop()
                    w.deadline = time.monotonic() + timeout if timeout else None
                    w.conn.send(tasks[w.index])
            busy = [w for w in pool if w.index is not None]
            deadlines = [w.deadline for w in busy if w.deadline is not None]
            wait_s = max(0.0, min(deadlines) - time.monotonic()) if deadlines else None
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=wait_s))
            for i, w in enumerate(pool):
                if w.index is None:
                    continue
                if w.conn in ready:
                    try:
                        finish(w, w.index, w.conn.recv())
                        continue
                    except (EOFError, OSError):
                        pass  # died while sending: handled as a crash below
                if w.conn in ready or w.process.sentinel in ready or not w.process.is_alive():
                    w.process.join(timeout=5)  # the pipe can close before the exit status is known
                    code = w.process.exitcode
                    why = f"crashed (signal {-code})" if code is not None and code < 0 else f"worker exited ({code})"
                    pool[i] = fail(w, why)
                elif w.deadline is not None and time.monotonic() >= w.deadline:
                    pool[i] = fail(w, f"timed out after {timeout:g} s")
        return results
    except Interrupted:
        for w in pool:
            if w.index is not None:
                pid = w.process.pid
                w.stop()
                on_kill(tasks[w.index], pid)
        raise
    finally:
        for w in pool:
            if w.process.is_alive():
                try:
                    w.conn.send(None)
                except OSError:
                    pass
            w.process.join(timeout=2)
            w.stop()
        for s, h in handlers.items():
            signal.signal(s, h)
