"""Run a pipeline of robconf steps over many logs (``robconf batch``).

A pipeline file (YAML) lists the steps to chain and their parameters (the names of the library
steps' parameters, ``-`` or ``_`` alike)::

    steps:
      - calibrate-apply: {calibration: cal.h5}
      - score: {task: ../configs/anbot-blasting.yaml}
      - roles: {risk: moderate, plot: png}

:func:`run_batch` runs it over every log, in parallel, each log independently:

- every step runs in-process in a worker (:func:`robconf.base.run_step`, what the commands
  call), so a batch result is what the same command lines give, without an interpreter
  start-up per step; workers are supervised processes (:mod:`robconf._pool`): a log that hangs
  past the pipeline's ``timeout`` or crashes its worker fails that log only;
- parameters are checked against the steps themselves before anything runs;
- the output of log ``LOGS/a/b.h5`` is ``OUT/a/b.h5`` (the path relative to the part of the
  pattern before its first wildcard), written atomically once every step succeeded;
- a log whose result exists, is newer than every input (the log, the pipeline file, the files
  named in step parameters) and opens as a valid log holding the final step's group is skipped,
  so an interrupted batch resumes where it stopped;
- a log that fails becomes a row with the one-line error; the others go on;
- ``summary.csv`` in the output folder has one row per log: subject, session, status, mean
  and minimum confidence, role changes, time under robot control, reactions per kind;
- SIGINT/SIGTERM stop the workers, remove their work folders and write the summary of what
  finished (:class:`BatchInterrupted`, exit 128 + signal number).

Parallelism is the local supervised pool by default, or a Dask distributed cluster when a
scheduler address (or a ``distributed.Client``) is given (there each log runs in the Dask
worker itself: Dask's nanny restarts a crashed worker, and no per-log timeout applies).
"""

from __future__ import annotations

import csv
import glob
import logging
import math
import os
import shutil
import time as _time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .exceptions import DataError, ParameterError, RobconfError, UsageError
from .export import spreadsheet_safe
from .io.files import atomic_text
from .pipeline import IMPORT, Pipeline, StepSpec, build_step, load_pipeline, parse_pipeline
from .progress import ProgressCallback, no_progress

__all__ = [
    "StepSpec",
    "Pipeline",
    "LogJob",
    "BatchResult",
    "BatchInterrupted",
    "SUMMARY_COLUMNS",
    "load_pipeline",
    "parse_pipeline",
    "expand_logs",
    "plan_jobs",
    "is_complete",
    "process_log",
    "summarise_result",
    "run_batch",
    "write_summary_csv",
]

#: the prefix of a worker's work folder beside the results: ``.robconf-batch-<pid>-<name>``
_WORK_PREFIX = ".robconf-batch-"

#: columns of summary.csv, in order
SUMMARY_COLUMNS = [
    "log", "result", "subject", "session", "scenario", "status", "error", "seconds",
    "C_mean", "C_min", "role_changes", "robot_time_s", "robot_time_frac",
    "reactions_unexpected", "reactions_human_initiated", "reactions_unknown",
    # robconf evaluate's counts, for a log with /roles and /truth episodes (simulated operators)
    "episodes", "caught", "missed", "false_takeovers", "latency_mean", "latency_max",
]

#: the columns of robconf evaluate's per-log row copied into a summary row
_EVALUATION_COLUMNS = ("episodes", "caught", "missed", "false_takeovers", "latency_mean", "latency_max")


# --------------------------------------------------------------------------- logs and jobs
_WILD = set("*?[")


def _glob_base(pattern: str) -> Path:
    """The folder part of a pattern before its first wildcard."""
    parts = Path(pattern).parts
    base: list[str] = []
    for part in parts[:-1]:
        if _WILD & set(part):
            break
        base.append(part)
    return Path(*base) if base else Path(".")


def expand_logs(patterns: Sequence[str], *, exclude: str | os.PathLike | None = None) -> list[tuple[Path, Path]]:
    """Expand log arguments into ``(log, relative_path)`` pairs, sorted, without duplicates.

    A pattern is expanded with ``**`` matching any depth; a folder means every ``*.h5`` below
    it; a plain file is itself. The relative path (used for the output) is taken from the
    part of the pattern before its first wildcard (or the folder given, or the file's folder).
    Files under ``exclude`` (the output folder) are left out.

    Raises
    ------
    UsageError
        A pattern matches nothing, or two logs would write the same result.
    """
    if not patterns:
        raise UsageError("no logs given", "robconf batch", "give files, folders or quoted patterns like 'logs/**/*.h5'")
    excl = Path(exclude).resolve() if exclude is not None else None
    seen: dict[Path, Path] = {}
    taken: set[Path] = set()
    out: list[tuple[Path, Path]] = []
    for pattern in patterns:
        pattern = os.path.expanduser(str(pattern))
        if _WILD & set(pattern):
            base = _glob_base(pattern)
            matches = [Path(m) for m in glob.glob(pattern, recursive=True)]
        elif Path(pattern).is_dir():
            base = Path(pattern)
            matches = [Path(m) for m in glob.glob(os.path.join(glob.escape(pattern), "**", "*.h5"), recursive=True)]
        elif Path(pattern).is_file():
            base = Path(pattern).parent
            matches = [Path(pattern)]
        else:
            raise UsageError("log does not exist", pattern)
        matches = [m for m in matches if m.is_file()]
        if excl is not None:
            matches = [m for m in matches if not m.resolve().is_relative_to(excl)]
        if not matches:
            raise UsageError("no log matches", pattern, "quote patterns so the shell does not expand them")
        for m in sorted(matches):
            real = m.resolve()
            if real in taken:
                continue
            taken.add(real)
            rel = Path(os.path.relpath(m, base)).with_suffix(".h5")
            if rel in seen:
                raise UsageError("two logs would write the same result", f"{seen[rel]} and {m}", f"both give {rel}")
            seen[rel] = m
            out.append((m, rel))
    return out


@dataclass(frozen=True)
class LogJob:
    """Everything a worker needs to process one log (plain data, picklable)."""

    log: str
    rel: str
    result: str
    pipeline: Pipeline
    force: bool = False


def plan_jobs(pipeline: Pipeline, logs: Sequence[tuple[Path, Path]], out_dir: str | os.PathLike, *,
              force: bool = False) -> list[LogJob]:
    """One :class:`LogJob` per log: where its result goes."""
    out = Path(out_dir)
    return [LogJob(str(log), rel.as_posix(), str(out / rel), pipeline, force) for log, rel in logs]


# --------------------------------------------------------------------------- one log
def _mtime(path: Path) -> float:
    return path.stat().st_mtime


def is_complete(job: LogJob) -> bool:
    """Whether a log's result can be kept: newer than every input, valid, final group present."""
    from .io import open_log

    result = Path(job.result)
    if not result.is_file():
        return False
    try:
        newest_input = max(_mtime(p) for p in [Path(job.log), *job.pipeline.input_files()])
        if _mtime(result) < newest_input:
            return False
        for step in job.pipeline.steps:
            if step.plot and not _plot_path(job, step).is_file():
                return False
        with open_log(result) as reader:
            return reader.has(job.pipeline.final_group)
    except (OSError, DataError, UsageError):
        return False


def _plot_path(job: LogJob, step: StepSpec) -> Path:
    return Path(job.result).with_suffix(f".{step.name}.{step.plot}")


def _work_dir(result: Path, pid: int) -> Path:
    return result.parent / f"{_WORK_PREFIX}{pid}-{result.stem}"


def _run_steps(job: LogJob) -> None:
    """Run every step of the pipeline on one log, in this process; the result appears only when
    all succeed (figures and the result live in a work folder beside it until then).

    The steps chain in memory (:meth:`robconf.Log.with_results`), as the library does, so every
    result group's provenance and every figure name the real log, not a work file; only an
    ``import`` first step writes the log it builds to the work folder (its input is lab files,
    not a log).
    """
    from .log import read_log

    result = Path(job.result)
    result.parent.mkdir(parents=True, exist_ok=True)
    work = _work_dir(result, os.getpid())
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    try:
        src = job.log
        steps = list(job.pipeline.steps)
        plots: list[tuple[Path, Path]] = []
        if steps and steps[0].name == IMPORT:
            src = str(work / f"{Path(job.result).stem}.imported.h5")  # not the result's own work name
            try:  # the Import step parses its options (rows, streams, rename) as `robconf import` does
                build_step(steps[0], job.pipeline.base).run(job.log, src)
            except RobconfError as exc:
                raise _StepFailed(IMPORT, str(exc)) from None
            steps = steps[1:]
        try:
            base = read_log(src)
        except RobconfError as exc:  # the first step is what could not read it
            raise _StepFailed(steps[0].name if steps else IMPORT, str(exc)) from None
        try:
            done: list[Any] = []
            for i, step in enumerate(steps):
                try:
                    lib_step = build_step(step, job.pipeline.base)
                    computed = lib_step.compute(base.with_results(*done) if done else base)
                    if step.plot:
                        plot = work / f"step{i}.{step.plot}"
                        computed.save_figures(plot)
                        plots.append((plot, _plot_path(job, step)))
                except RobconfError as exc:
                    raise _StepFailed(step.name, str(exc)) from None
                done = [r for r in done if r.group != computed.group] + [computed]  # a step re-run replaces its group
            final = work / f"{result.stem}.h5"
            try:
                (base.with_results(*done) if done else base).save(final)
            except RobconfError as exc:
                raise _StepFailed(steps[-1].name if steps else IMPORT, str(exc)) from None
        finally:
            base.close()
        for tmp_plot, final_plot in plots:
            if tmp_plot.is_file():
                os.replace(tmp_plot, final_plot)
        os.replace(final, result)
    finally:
        shutil.rmtree(work, ignore_errors=True)


class _StepFailed(Exception):
    def __init__(self, step: str, message: str):
        super().__init__(f"{step}: {message}")


def summarise_result(path: str | os.PathLike) -> dict[str, Any]:
    """The summary figures of one result log (what it has; absent groups give empty cells)."""
    import numpy as np

    from .evaluation import EPISODE_TABLES, evaluate  # lazy: only summaries of role-change results need it
    from .io import open_log
    from .role_change import robot_time

    row: dict[str, Any] = {}
    with open_log(path) as reader:
        meta = reader.meta
        for key in ("subject", "session", "scenario"):
            row[key] = "" if meta.get(key) is None else str(meta.get(key))
        if reader.has("/confidence/C"):
            C = np.asarray(reader.read_group("/confidence").datasets["C"], dtype=float)
            finite = C[np.isfinite(C)]
            row["C_mean"] = float(finite.mean()) if finite.size else float("nan")
            row["C_min"] = float(finite.min()) if finite.size else float("nan")
        if reader.has("/roles/leader"):
            roles = reader.read_group("/roles").datasets
            t = np.asarray(roles["time"], dtype=float)
            leader = np.asarray(roles["leader"])
            t_step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
            # leader[k] holds from t_k until t_{k+1}; the last step lasts one grid period
            row["robot_time_s"] = robot_time(t, leader, t_step)
            span = float(t[-1] - t[0] + t_step) if len(t) else 0.0
            row["robot_time_frac"] = row["robot_time_s"] / span if span > 0 else float("nan")
            if reader.has("/roles/changes"):
                row["role_changes"] = int(len(reader.read_table("/roles/changes")["time"]))
            else:
                row["role_changes"] = int(np.count_nonzero(np.diff(np.concatenate(([0], leader)))))
        if reader.has("/reactions"):
            kinds = [str(k) for k in reader.read_table("/reactions").get("kind", [])]
            for kind in ("unexpected", "human_initiated", "unknown"):
                row[f"reactions_{kind}"] = sum(k == kind for k in kinds)
        has_truth = reader.has("/roles/leader") and any(reader.has(f"/truth/{t}") for t in EPISODE_TABLES)
    if has_truth:
        evaluation = evaluate([path])
        row.update({c: evaluation.logs[0][c] for c in _EVALUATION_COLUMNS})
    return row


def process_log(job: LogJob) -> dict[str, Any]:
    """Run (or skip) one log and return its summary row; never raises for a bad log.

    Warnings the steps log are collected in the row (``warnings``) rather than printed, so
    parallel workers do not interleave lines on the terminal.
    """
    from ._logging import logger

    start = _time.perf_counter()
    cpu0 = _time.process_time()
    row: dict[str, Any] = {"log": job.log, "result": job.result}
    collected = _Collect()
    logger.addHandler(collected)
    try:
        if not job.force and is_complete(job):
            row["status"] = "skipped"
        else:
            _run_steps(job)
            row["status"] = "ok"
        row.update(summarise_result(job.result))
    except _StepFailed as exc:
        row.update(status="failed", error=" ".join(str(exc).split()))
    except Exception as exc:  # a worker must report, not die: the row carries the reason
        row.update(status="failed", error=" ".join(f"internal error: {type(exc).__name__}: {exc}".split()))
    finally:
        logger.removeHandler(collected)
    row["seconds"] = _time.perf_counter() - start
    row["cpu_s"] = _time.process_time() - cpu0
    if collected.messages:
        row["warnings"] = collected.messages
    if row["status"] == "failed":
        _fill_meta(row, job.log)
    return row


class _Collect(logging.Handler):
    """Keeps the warning lines of one log's steps."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def _failed_row(job: LogJob, reason: str) -> dict[str, Any]:
    row: dict[str, Any] = {"log": job.log, "result": job.result, "status": "failed", "error": reason}
    _fill_meta(row, job.log)
    return row


def _remove_work(job: LogJob, pid: int) -> None:
    """What a killed worker left of this log: its work folder."""
    shutil.rmtree(_work_dir(Path(job.result), pid), ignore_errors=True)


def remove_stale_work(out_dir: str | os.PathLike) -> list[Path]:
    """Remove work folders of earlier runs whose process is gone (killed batches); returns them."""
    removed = []
    for work in Path(out_dir).rglob(f"{_WORK_PREFIX}*"):
        pid_text = work.name[len(_WORK_PREFIX):].split("-", 1)[0]
        if not work.is_dir() or not pid_text.isdigit():
            continue
        try:
            os.kill(int(pid_text), 0)
            continue  # that process still runs (another batch writing here)
        except ProcessLookupError:
            pass
        except PermissionError:
            continue
        shutil.rmtree(work, ignore_errors=True)
        removed.append(work)
    return removed


def _fill_meta(row: dict[str, Any], log: str) -> None:
    """Subject and session of a failed log, when the input is readable at all."""
    from .io import open_log

    try:
        with open_log(log) as reader:
            meta = reader.meta
    except Exception:
        return
    for key in ("subject", "session", "scenario"):
        row.setdefault(key, "" if meta.get(key) is None else str(meta.get(key)))


# --------------------------------------------------------------------------- many logs
@dataclass
class BatchResult:
    """Rows of the batch (one per log, in the order of the logs) and where the summary is."""

    rows: list[dict[str, Any]]
    summary_path: str
    seconds: float
    workers: int | str
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r.get("status") == "failed"]

    @property
    def outputs(self) -> list[str]:
        """The result files of the logs that ran or were up to date (what a report covers)."""
        folder = Path(self.summary_path).parent
        return [str(folder / r["result"]) for r in self.rows if r.get("status") in ("ok", "skipped")]


def _check_scheduler(scheduler: Any) -> None:
    schemes = ("tcp://", "tls://", "inproc://", "ucx://", "ws://", "wss://")
    if isinstance(scheduler, str) and not scheduler.startswith(schemes):
        raise UsageError(f"bad scheduler address {scheduler!r}", "scheduler",
                         "give tcp://HOST:PORT of a Dask scheduler")


def _run_dask(jobs: list[LogJob], scheduler: Any, progress: ProgressCallback) -> tuple[list[dict[str, Any]], str]:
    from distributed import Client, as_completed

    own = isinstance(scheduler, str)
    try:
        client = Client(scheduler, timeout="5s") if own else scheduler
    except (OSError, TimeoutError) as exc:
        raise UsageError("cannot connect to the Dask scheduler", str(scheduler), str(exc) or None) from None
    try:
        workers = len(client.scheduler_info().get("workers", {}))
        futures = client.map(process_log, jobs, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        rows: list[dict[str, Any] | None] = [None] * len(jobs)
        for done, future in enumerate(as_completed(futures), 1):
            rows[index[future.key]] = future.result()
            progress(done, len(jobs))
        return [r for r in rows if r is not None], f"dask ({workers} workers)"
    finally:
        if own:
            client.close()


def _run_local(jobs: list[LogJob], n_jobs: int, timeout: float | None,
               progress: ProgressCallback) -> list[dict[str, Any]]:
    from ._pool import run_supervised

    done = [0]

    def tick(i: int, row: Any) -> None:
        done[0] += 1
        progress(done[0], len(jobs))

    return run_supervised(process_log, jobs, workers=n_jobs, timeout=timeout, on_failure=_failed_row,
                          on_result=tick, on_kill=_remove_work)


def run_batch(
    pipeline: Pipeline,
    logs: Sequence[str],
    out_dir: str | os.PathLike,
    *,
    jobs: int = 1,
    scheduler: Any = None,
    force: bool = False,
    progress: ProgressCallback = no_progress,
) -> BatchResult:
    """Run a pipeline over many logs and write ``summary.csv``.

    Parameters
    ----------
    pipeline : Pipeline
        From :func:`load_pipeline` or :func:`parse_pipeline`.
    logs : sequence of str
        Files, folders or glob patterns (``**`` matches any depth).
    out_dir : path-like
        Existing folder; results go to ``out_dir/<relative path>.h5``.
    jobs : int
        Local worker processes (supervised, see :mod:`robconf._pool`); ``-1`` uses every core.
    scheduler : str or distributed.Client, optional
        Run on a Dask cluster instead (``tcp://HOST:PORT``).
    force : bool
        Re-run logs whose results are complete.
    progress : callable
        ``progress(done, total)`` in logs.

    Returns
    -------
    BatchResult
        One row per log (status ``ok``, ``skipped`` or ``failed`` with ``error``).

    Raises
    ------
    UsageError
        Missing output folder, no logs, bad ``jobs`` or scheduler address (before anything runs).
    """
    out = Path(out_dir)
    if not out.is_dir():
        raise UsageError("output folder does not exist", str(out), "create it first; robconf does not")
    if not os.access(out, os.W_OK):
        raise UsageError("output folder is not writable", str(out))
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs == 0 or jobs < -1:
        raise ParameterError("jobs", "a positive integer or -1", jobs, "run_batch")
    _check_scheduler(scheduler)
    if scheduler is not None and jobs != 1:
        raise UsageError("jobs and scheduler exclude each other", "jobs",
                         "with a Dask cluster the workers it has decide the parallelism")
    pairs = expand_logs(list(logs), exclude=out)
    job_list = plan_jobs(pipeline, pairs, out, force=force)
    remove_stale_work(out)
    start = _time.perf_counter()
    progress(0, len(job_list))
    summary = out / "summary.csv"
    workers: int | str
    if scheduler is not None:
        rows, workers = _run_dask(job_list, scheduler, progress)
    else:
        from ._pool import Interrupted

        n = jobs if jobs > 0 else (os.cpu_count() or 1)
        workers = min(n, max(1, len(job_list)))
        try:
            rows = _run_local(job_list, int(workers), pipeline.timeout, progress)
        except Interrupted as stop:
            rows = [r if r is not None else {"status": "interrupted", "error": "not finished: the batch was stopped"}
                    for r in stop.results]
            _finish_rows(rows, job_list)
            write_summary_csv(rows, summary)
            raise BatchInterrupted(stop.signum, str(summary)) from None
    _finish_rows(rows, job_list)
    write_summary_csv(rows, summary)
    counts = {s: sum(r.get("status") == s for r in rows) for s in ("ok", "skipped", "failed")}
    return BatchResult(rows, str(summary), _time.perf_counter() - start, workers, counts)


def _finish_rows(rows: list[dict[str, Any]], jobs: list[LogJob]) -> None:
    for row, job in zip(rows, jobs):
        row["log"] = job.log
        row["result"] = job.rel


class BatchInterrupted(RobconfError):
    """SIGINT or SIGTERM stopped the batch; the summary of what finished was written.

    The exit code is 128 + the signal's number (130 for Ctrl-C, 143 for SIGTERM), as a shell
    reports a process stopped by that signal.
    """

    def __init__(self, signum: int, summary: str):
        import signal

        super().__init__(f"interrupted by {signal.Signals(signum).name}", summary,
                         "results that finished are kept; run the same command again to resume")
        self.exit_code = 128 + signum


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.6g}"
    return spreadsheet_safe(str(value))


def write_summary_csv(rows: Iterable[dict[str, Any]], path: str | os.PathLike) -> None:
    """Write the summary rows as CSV, atomically; text cells cannot start a spreadsheet formula."""
    with atomic_text(path) as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(SUMMARY_COLUMNS)
        for row in rows:
            writer.writerow([_cell(row.get(c)) for c in SUMMARY_COLUMNS])
