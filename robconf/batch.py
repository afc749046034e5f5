"""Run a pipeline of robconf steps over many logs (``robconf batch``).

A pipeline file (YAML) lists the steps to chain and their options::

    steps:
      - calibrate-apply: {calibration: cal.h5}
      - score: {task: ../configs/anbot-blasting.yaml}
      - roles: {risk: moderate}

:func:`run_batch` runs it over every log, in parallel, each log independently:

- every step runs as the ``robconf`` command itself, in a child process
  (``python -m robconf_cli.main STEP IN -o OUT``): a batch result is byte for byte what the
  same command line gives, a crash or memory blow-up in one log cannot take the others (or
  the worker pool) down, and a Dask worker needs nothing but robconf installed. The price is
  the interpreter start-up per step (about half a second), small next to a step on a real log;
- the output of log ``LOGS/a/b.h5`` is ``OUT/a/b.h5`` (the path relative to the part of the
  pattern before its first wildcard), written atomically once every step succeeded;
- a log whose result exists, is newer than every input (the log, the pipeline file, the files
  named in step options) and opens as a valid log holding the final step's group is skipped,
  so an interrupted batch resumes where it stopped;
- a log that fails becomes a row with the one-line error; the others go on;
- ``summary.csv`` in the output folder has one row per log: subject, session, status, mean
  and minimum confidence, role changes, time under robot control, reactions per kind.

Parallelism is joblib (local processes) by default, or a Dask distributed cluster when a
scheduler address (or a ``distributed.Client``) is given.
"""

from __future__ import annotations

import csv
import glob
import io as _io
import math
import os
import subprocess
import sys
import tempfile
import time as _time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from .exceptions import DataError, SpecError, UsageError
from .progress import ProgressCallback, no_progress

__all__ = [
    "STEPS",
    "StepSpec",
    "Pipeline",
    "LogJob",
    "BatchResult",
    "SUMMARY_COLUMNS",
    "load_pipeline",
    "parse_pipeline",
    "expand_logs",
    "plan_jobs",
    "step_argv",
    "is_complete",
    "process_log",
    "summarise_result",
    "run_batch",
    "write_summary_csv",
]


@dataclass(frozen=True)
class _StepInfo:
    """How a pipeline step maps onto the command line."""

    command: tuple[str, ...]   # argv words after ``robconf``
    group: str                 # the group the step adds (checked when resuming)
    path_options: tuple[str, ...] = ()  # options naming input files (resolved, tracked for mtime)


#: pipeline step name -> command words, result group, options that name input files
STEPS: dict[str, _StepInfo] = {
    "import": _StepInfo(("import",), "/streams", ()),
    "calibrate-apply": _StepInfo(("calibrate", "apply"), "/calibrated/grip", ("calibration",)),
    "predict-orientation": _StepInfo(("predict-orientation",), "/orientation", ("model", "calibration")),
    "detect-reactions": _StepInfo(("detect-reactions",), "/reactions", ("calibration",)),
    "score": _StepInfo(("score",), "/confidence", ("task", "calibration")),
    "roles": _StepInfo(("roles",), "/roles", ("task",)),
}

#: options a pipeline may not set: the batch owns input, output and where figures go
_RESERVED = {"output", "o", "in_place", "json", "quiet", "q", "help", "plot"}

#: columns of summary.csv, in order
SUMMARY_COLUMNS = [
    "log", "result", "subject", "session", "scenario", "status", "error", "seconds",
    "C_mean", "C_min", "role_changes", "robot_time_s", "robot_time_frac",
    "reactions_unexpected", "reactions_human_initiated", "reactions_unknown",
]


# --------------------------------------------------------------------------- pipeline file
class StepSpec(BaseModel):
    """One step of a pipeline: its name and its command-line options."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    options: dict[str, Any] = {}
    plot: str | None = None

    @field_validator("name")
    @classmethod
    def _known(cls, value: str) -> str:
        if value not in STEPS:
            raise ValueError(f"unknown step {value!r}; steps: {', '.join(STEPS)}")
        return value

    @field_validator("plot")
    @classmethod
    def _plot_ext(cls, value: str | None) -> str | None:
        if value is not None and value.lower() not in ("png", "svg", "pdf"):
            raise ValueError(f"plot must be png, svg or pdf, got {value!r}")
        return None if value is None else value.lower()


class Pipeline(BaseModel):
    """A validated pipeline file.

    ``base`` is the folder relative paths in step options are resolved against (the pipeline
    file's folder) and ``source`` the pipeline file itself (an input for resumption).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str | None = None
    steps: list[StepSpec]
    timeout: float | None = None
    base: str = "."
    source: str | None = None

    @field_validator("steps")
    @classmethod
    def _order(cls, steps: list[StepSpec]) -> list[StepSpec]:
        if not steps:
            raise ValueError("a pipeline needs at least one step")
        names = [s.name for s in steps]
        if "import" in names[1:]:
            raise ValueError("import can only be the first step")
        return steps

    @field_validator("timeout")
    @classmethod
    def _positive(cls, value: float | None) -> float | None:
        if value is not None and not value > 0:
            raise ValueError("timeout must be a positive number of seconds")
        return value

    @property
    def final_group(self) -> str:
        return STEPS[self.steps[-1].name].group

    def input_files(self) -> list[Path]:
        """Files other than the log the result depends on (pipeline, task specs, models ...)."""
        files = [Path(self.source)] if self.source else []
        for step in self.steps:
            for key in STEPS[step.name].path_options:
                if key in step.options:
                    files.append(Path(_resolve(step.options[key], self.base)))
        return files


def _resolve(value: Any, base: str) -> str:
    path = Path(os.path.expanduser(str(value)))
    return str(path if path.is_absolute() else Path(base) / path)


def _format_loc(loc: Sequence[Any]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def parse_pipeline(data: Any, *, where: str = "pipeline", base: str = ".", source: str | None = None) -> Pipeline:
    """Validate a parsed pipeline document.

    Parameters
    ----------
    data : mapping
        ``{"steps": [{"score": {...}}, "roles", ...], "name": ..., "timeout": ...}``; a step is a
        step name alone, or a one-key mapping from the name to its options (``plot: png`` among
        them asks for the step's figure beside the result).
    where : str
        The file name used in error messages.
    base : str
        Folder relative file options are resolved against.

    Raises
    ------
    SpecError
        Naming the place: ``pipeline.yaml:steps[1].score.tsk: unknown option``.
    """
    if not isinstance(data, dict):
        raise SpecError("a pipeline must be a mapping with a steps list", where, "see docs/batch_online.md")
    raw_steps = data.get("steps")
    if not isinstance(raw_steps, list):
        raise SpecError("steps: must be a list of steps", f"{where}:steps", "e.g. steps: [score, roles]")
    steps = []
    for i, item in enumerate(raw_steps):
        place = f"{where}:steps[{i}]"
        if isinstance(item, str):
            name, options = item, {}
        elif isinstance(item, dict) and len(item) == 1:
            name, options = next(iter(item.items()))
            options = {} if options is None else options
        else:
            raise SpecError("a step is a name or a one-key mapping {name: {options}}", place)
        if not isinstance(options, dict):
            raise SpecError("step options must be a mapping", f"{place}.{name}")
        clean: dict[str, Any] = {}
        plot = None
        for key, value in options.items():
            key_norm = str(key).replace("-", "_")
            if key_norm == "plot":
                plot = None if value in (None, False) else ("png" if value is True else str(value))
                continue
            if key_norm in _RESERVED:
                raise SpecError(f"option {key!r} is set by robconf batch itself", f"{place}.{name}.{key}")
            if isinstance(value, dict) or (isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value)):
                raise SpecError("an option value must be a scalar or a list of scalars", f"{place}.{name}.{key}")
            clean[key_norm] = value
        steps.append({"name": name, "options": clean, "plot": plot})
    doc = {k: v for k, v in data.items() if k != "steps"}
    try:
        pipeline = Pipeline(steps=steps, base=str(base), source=source, **doc)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = list(err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if loc[:1] == ["steps"] and len(loc) >= 2 and isinstance(loc[1], int):
            place = f"{where}:steps[{loc[1]}]"
            if len(loc) > 2 and loc[2] != "name":
                place += "." + _format_loc(loc[2:])
        else:
            place = f"{where}:{_format_loc(loc)}" if loc else where
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
            hint = "allowed: name, steps, timeout"
        else:
            hint = None
        raise SpecError(msg, place, hint) from None
    for i, step in enumerate(pipeline.steps):
        for key in STEPS[step.name].path_options:
            if key in step.options:
                path = _resolve(step.options[key], pipeline.base)
                if not Path(path).is_file():
                    raise SpecError(f"file not found: {path}", f"{where}:steps[{i}].{step.name}.{key}",
                                    "relative paths are relative to the pipeline file")
    return pipeline


def load_pipeline(path: str | os.PathLike) -> Pipeline:
    """Read and validate a pipeline YAML file; relative paths in it are relative to it."""
    path = Path(path)
    if not path.is_file():
        raise UsageError("pipeline file does not exist", str(path))
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except RecursionError:
        raise SpecError("pipeline is nested too deeply to be a pipeline", str(path)) from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f"{path}:{line + 1}" if line is not None else str(path)
        raise SpecError("pipeline is not valid YAML", where, str(getattr(exc, "problem", "")) or None) from None
    return parse_pipeline(data, where=str(path), base=str(path.parent), source=str(path))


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


def plan_jobs(pipeline: Pipeline, logs: Sequence[tuple[Path, Path]], out_dir: str | os.PathLike, *, force: bool = False) -> list[LogJob]:
    """One :class:`LogJob` per log: where its result goes."""
    out = Path(out_dir)
    return [LogJob(str(log), rel.as_posix(), str(out / rel), pipeline, force) for log, rel in logs]


def _option_args(name: str, value: Any, base: str, path_like: bool) -> list[str]:
    flag = "--" + name.replace("_", "-")
    if value is None or value is False:
        return []
    if value is True:
        return [flag]
    values = value if isinstance(value, list) else [value]
    args: list[str] = []
    for v in values:
        text = _resolve(v, base) if path_like else (str(v).lower() if isinstance(v, bool) else str(v))
        args += [flag, text]
    return args


def step_argv(step: StepSpec, src: str, dest: str, pipeline: Pipeline, plot: str | None = None) -> list[str]:
    """The ``robconf`` argv (after the program name) of one step on one file."""
    info = STEPS[step.name]
    argv = [*info.command, src, "-o", dest]
    for key, value in step.options.items():
        argv += _option_args(key, value, pipeline.base, key in info.path_options)
    if plot:
        argv += ["--plot", plot]
    return argv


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


def _error_line(stderr: str, stdout: str, code: int) -> str:
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("error:")]
    line = errors[-1] if errors else (lines[-1] if lines else f"exit code {code}")
    return " ".join(line.removeprefix("error:").split())


def _run_steps(job: LogJob) -> None:
    """Run every step of the pipeline on one log; the result appears only when all succeed."""
    result = Path(job.result)
    result.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".robconf-batch-", dir=result.parent) as work:
        src = job.log
        plots: list[tuple[Path, Path]] = []
        for i, step in enumerate(job.pipeline.steps):
            dest = str(Path(work) / f"step{i}.h5")
            plot = None
            if step.plot:
                plot = str(Path(work) / f"step{i}.{step.plot}")
                plots.append((Path(plot), _plot_path(job, step)))
            argv = [sys.executable, "-m", "robconf_cli.main", *step_argv(step, src, dest, job.pipeline, plot)]
            env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="200")
            try:
                proc = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=job.pipeline.timeout,
                                      stdin=subprocess.DEVNULL)
            except subprocess.TimeoutExpired:
                raise _StepFailed(step.name, f"timed out after {job.pipeline.timeout:g} s") from None
            if proc.returncode != 0:
                raise _StepFailed(step.name, _error_line(proc.stderr, proc.stdout, proc.returncode))
            if not Path(dest).is_file():
                raise _StepFailed(step.name, "the step wrote no output")
            if i > 0 and src != job.log:
                os.unlink(src)  # the previous intermediate is no longer needed
            src = dest
        for tmp_plot, final_plot in plots:
            if tmp_plot.is_file():
                os.replace(tmp_plot, final_plot)
        os.replace(src, result)


class _StepFailed(Exception):
    def __init__(self, step: str, message: str):
        super().__init__(f"{step}: {message}")


def _finite(value: float) -> float:
    return float(value) if value is not None and math.isfinite(value) else float("nan")


def summarise_result(path: str | os.PathLike) -> dict[str, Any]:
    """The summary figures of one result log (what it has; absent groups give empty cells)."""
    import numpy as np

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
    return row


def _children_cpu() -> float:
    import resource

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def process_log(job: LogJob) -> dict[str, Any]:
    """Run (or skip) one log and return its summary row; never raises for a bad log."""
    start = _time.perf_counter()
    row: dict[str, Any] = {"log": job.log, "result": job.result}
    try:
        if not job.force and is_complete(job):
            row["status"] = "skipped"
        else:
            cpu0 = _children_cpu()
            _run_steps(job)
            # CPU seconds of the step processes (approximate when threads share a process)
            row["cpu_s"] = _children_cpu() - cpu0
            row["status"] = "ok"
        row.update(summarise_result(job.result))
    except _StepFailed as exc:
        row.update(status="failed", error=str(exc))
    except Exception as exc:  # a worker must report, not die: the row carries the reason
        row.update(status="failed", error=" ".join(f"{type(exc).__name__}: {exc}".split()))
    row["seconds"] = _time.perf_counter() - start
    if row["status"] == "failed":
        _fill_meta(row, job.log)
    return row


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


def _check_scheduler(scheduler: Any) -> None:
    if isinstance(scheduler, str) and not scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://", "ws://", "wss://")):
        raise UsageError(f"bad scheduler address {scheduler!r}", "--scheduler", "give tcp://HOST:PORT of a Dask scheduler")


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


def _run_joblib(jobs: list[LogJob], n_jobs: int, progress: ProgressCallback) -> list[dict[str, Any]]:
    from joblib import Parallel, delayed

    rows: list[dict[str, Any] | None] = [None] * len(jobs)
    if n_jobs == 1:  # no pool to start: same code path as a worker, in this process
        for i, job in enumerate(jobs):
            rows[i] = process_log(job)
            progress(i + 1, len(jobs))
        return rows  # type: ignore[return-value]
    parallel = Parallel(n_jobs=n_jobs, backend="loky", return_as="generator_unordered")
    out = parallel(delayed(_indexed)(i, job) for i, job in enumerate(jobs))
    for done, (i, row) in enumerate(out, 1):
        rows[i] = row
        progress(done, len(jobs))
    return rows  # type: ignore[return-value]


def _indexed(i: int, job: LogJob) -> tuple[int, dict[str, Any]]:
    return i, process_log(job)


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
        Local worker processes (joblib); ``-1`` uses every core.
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
        raise UsageError(f"jobs must be a positive number or -1, got {jobs!r}", "--jobs")
    _check_scheduler(scheduler)
    if scheduler is not None and jobs != 1:
        raise UsageError("--jobs and --scheduler exclude each other", "--jobs",
                         "with a Dask cluster the workers it has decide the parallelism")
    pairs = expand_logs(list(logs), exclude=out)
    job_list = plan_jobs(pipeline, pairs, out, force=force)
    start = _time.perf_counter()
    progress(0, len(job_list))
    if scheduler is not None:
        rows, workers = _run_dask(job_list, scheduler, progress)
    else:
        n = jobs if jobs > 0 else (os.cpu_count() or 1)
        n = min(n, max(1, len(job_list)))
        rows, workers = _run_joblib(job_list, n, progress), n
    for row, job in zip(rows, job_list):
        row["log"] = job.log
        row["result"] = job.rel
    summary = out / "summary.csv"
    write_summary_csv(rows, summary)
    counts = {s: sum(r.get("status") == s for r in rows) for s in ("ok", "skipped", "failed")}
    return BatchResult(rows, str(summary), _time.perf_counter() - start, workers, counts)


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.6g}"
    return str(value)


def write_summary_csv(rows: Iterable[dict[str, Any]], path: str | os.PathLike) -> None:
    """Write the summary rows as CSV (atomically: a temporary file renamed over ``path``)."""
    buf = _io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(SUMMARY_COLUMNS)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in SUMMARY_COLUMNS])
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
