"""A forking runner: ``robconf`` command lines in fresh, resource-limited child processes.

Starting Python and importing numpy, h5py, scikit-learn ... takes about a second, which would
make a corpus of a hundred cases slow. This runner imports everything once and then forks one
child per command line: each child is a separate process with its own address-space, CPU and
file-size limits, its own working directory, stdin and stdout/stderr files, and runs exactly
what ``robconf`` runs (``robconf_cli.main.main()`` with ``sys.argv``). The parent only waits,
kills a child that outlives its timeout, and reports.

Protocol: one JSON request per line on stdin (``argv``, ``cwd``, ``stdin`` path or null,
``timeout``), one JSON reply per line on stdout (``code``, ``signal``, ``stdout``, ``stderr``,
``seconds``, ``timed_out``, ``max_rss_mb`` of the child and ``baseline_rss_mb`` of the runner,
and ``error_class``: the names of the exception class that reached the command line and its
bases, comma-separated (``ParameterError,UsageError,RobconfError,Exception,BaseException,object``),
or null when the error was not one of robconf's own, e.g. Typer's option parsing).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: no threads to fork with
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import json  # noqa: E402
import resource  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

#: Address space a child may add to what the runner already maps (the preloaded libraries).
EXTRA_MEMORY = 1536 * 1024 * 1024
CPU_SECONDS = 60


def _preload() -> None:
    import h5py  # noqa: F401
    import numpy  # noqa: F401
    import pydantic  # noqa: F401
    import scipy.signal  # noqa: F401
    import sklearn.pipeline  # noqa: F401
    import skops.io  # noqa: F401
    import yaml  # noqa: F401

    import robconf_cli.main  # noqa: F401
    from robconf import io  # noqa: F401
    from robconf.scoring import spec  # noqa: F401

    for name in ("robconf.calibration", "robconf.orientation", "robconf.reactions", "robconf.role_change.step",
                 "robconf.scoring.confidence", "robconf.export", "robconf.importers", "robconf.batch",
                 "matplotlib.pyplot"):
        try:
            __import__(name)
        except Exception:  # noqa: BLE001 - a module still being written; the child imports it itself
            pass


def _address_space() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def _record_error_class(path: str) -> None:
    """Write the class of the RobconfError the CLI reports into ``path``.

    ``cli/main.py`` passes every RobconfError it turns into an exit code through ``_as_flag``
    (which names the flag of a ParameterError); wrapping it sees exactly that exception.
    """
    import robconf_cli.main as cli_main

    original = cli_main._as_flag

    def recording(exc, *args, **kwargs):
        with open(path, "w") as fh:
            fh.write(",".join(cls.__name__ for cls in type(exc).__mro__))
        return original(exc, *args, **kwargs)

    cli_main._as_flag = recording


def _child(req: dict, out_path: str, err_path: str, class_path: str) -> None:
    limit = _address_space() + EXTRA_MEMORY
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_SECONDS, CPU_SECONDS))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    os.chdir(req["cwd"])
    stdin = os.open(req["stdin"], os.O_RDONLY) if req.get("stdin") else os.open(os.devnull, os.O_RDONLY)
    os.dup2(stdin, 0)
    os.dup2(os.open(out_path, os.O_WRONLY), 1)
    os.dup2(os.open(err_path, os.O_WRONLY), 2)
    sys.stdin = open(0, closefd=False)
    sys.stdout = open(1, "w", closefd=False)
    sys.stderr = open(2, "w", closefd=False)
    sys.argv = ["robconf", *req["argv"]]
    code = 0
    try:
        _record_error_class(class_path)
        from robconf_cli.main import main

        main()
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:  # noqa: BLE001 - shown as the CLI would show an escaped exception
        import traceback

        traceback.print_exc()
        code = 1
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    finally:
        os._exit(code)


def run(req: dict) -> dict:
    fd_out, out_path = tempfile.mkstemp(prefix="robconf-run-out-")
    fd_err, err_path = tempfile.mkstemp(prefix="robconf-run-err-")
    fd_class, class_path = tempfile.mkstemp(prefix="robconf-run-class-")
    os.close(fd_out)
    os.close(fd_err)
    os.close(fd_class)
    start = time.monotonic()
    pid = os.fork()
    if pid == 0:
        _child(req, out_path, err_path, class_path)
    timed_out = False
    while True:
        done, status, usage = os.wait4(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() - start > req.get("timeout", 60):
            os.kill(pid, signal.SIGKILL)
            _, status, usage = os.wait4(pid, 0)
            timed_out = True
            break
        time.sleep(0.002)
    seconds = time.monotonic() - start
    with open(out_path, "rb") as fh:
        stdout = fh.read()
    with open(err_path, "rb") as fh:
        stderr = fh.read()
    with open(class_path) as fh:
        error_class = fh.read() or None
    os.unlink(out_path)
    os.unlink(err_path)
    os.unlink(class_path)
    return {
        "code": os.WEXITSTATUS(status) if os.WIFEXITED(status) else None,
        "signal": os.WTERMSIG(status) if os.WIFSIGNALED(status) else None,
        "stdout": stdout.decode("utf-8", "replace"),
        "stdout_bytes": len(stdout),
        "stderr": stderr.decode("utf-8", "replace"),
        "seconds": seconds,
        "timed_out": timed_out,
        "max_rss_mb": usage.ru_maxrss / 1024,  # the child's peak resident memory (Linux: kB)
        "baseline_rss_mb": BASELINE_RSS_MB,
        "error_class": error_class,
    }


BASELINE_RSS_MB = 0.0


def main() -> None:
    global BASELINE_RSS_MB
    _preload()
    BASELINE_RSS_MB = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        if line.strip():
            print(json.dumps(run(json.loads(line))), flush=True)


if __name__ == "__main__":
    main()
