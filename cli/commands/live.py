"""``robconf live``: score Lab Streaming Layer streams online and publish C, Ω, leader and φ on LSL."""

from __future__ import annotations

import json
import signal
import sys
import threading
from pathlib import Path
from typing import Annotated, Any

import typer

from robconf._docs import cli_help

from ..options import JsonOpt, QuietOpt


def live(
    task: Annotated[Path, typer.Option("--task", "-t", help="Task spec (YAML).")],
    inputs: Annotated[list[str] | None, typer.Option(
        "--in", help="NAME=LSL_STREAM: read robconf stream NAME from the LSL stream of that name or type "
                     "(repeatable; default: each stream the spec reads, by its own name).")] = None,
    maps: Annotated[list[str] | None, typer.Option(
        "--map", help="STREAM/SIGNAL=CHANNEL[,CHANNEL...]: channels by label or 0-based number (repeatable).")] = None,
    out: Annotated[str, typer.Option("--out", help="Name of the LSL outlet published.")] = "robconf",
    record: Annotated[str | None, typer.Option(
        "--record", help="Write the received samples and the results to this log at the end.")] = None,
    duration: Annotated[float | None, typer.Option("--duration", help="Stop after this many seconds.")] = None,
    timeout: Annotated[float, typer.Option("--timeout", help="Seconds to wait for each LSL stream.")] = 10.0,
    scorer_delay: Annotated[float | None, typer.Option("--scorer-delay", help=cli_help("scorer_delay"))] = None,
    inlet_timeout: Annotated[float | None, typer.Option("--inlet-timeout", help=cli_help("inlet_timeout"))] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Score LSL streams as they arrive and publish every update step on an LSL outlet.

    The outlet (--out) has channels C, omega, leader (0 human, 1 robot) and phi[<component>],
    one sample per update step stamped t_k on the LSL clock. Prints a line per second (C, Ω,
    leader, lag); --json prints one JSON line per step and a summary line. Ctrl-C, SIGTERM or
    --duration end the run; --record then writes the samples received, their offline score
    (/confidence, /roles) and the live steps (/live), atomically.

    Example: robconf live --task configs/role-change.yaml --in robot=KukaState --record session.h5
    """
    from robconf.exceptions import UsageError
    from robconf.io import check_output_path
    from robconf.live import LiveSession, parse_inputs, parse_maps, spec_streams
    from robconf.scoring.spec import read_spec

    if record is not None:
        if record == "-":
            raise UsageError("--record needs a file", "robconf live", "stdout carries the live lines")
        check_output_path(record)
    if duration is not None and not duration > 0:
        raise UsageError(f"--duration must be positive, got {duration:g}", "robconf live")
    spec = read_spec(task)
    wanted, channel_maps = parse_inputs(inputs or [], spec_streams(spec)), parse_maps(maps or [])
    session = LiveSession(spec, out, scorer_delay=scorer_delay, inlet_timeout=inlet_timeout,
                          record=record is not None)
    session.open(wanted, channel_maps, timeout=timeout)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    printer = _Printer(json_out, quiet)
    session.run(duration, stop.is_set, printer)
    summary: dict[str, Any] = {"out": out, **session.live_result().summary()}
    if record is not None:
        log, differences = session.recording({"task": str(spec.task)})
        log.save(record)
        summary.update(record=record, matches_offline=not differences, differences=differences)
        if differences:
            from robconf._logging import logger

            logger.warning("the live steps differ from the offline score of the recording: %s",
                           "; ".join(differences))
    printer.done(summary)


class _Printer:
    """One JSON line per step (--json), else a line per second."""

    def __init__(self, json_out: bool, quiet: bool):
        self.json_out, self.quiet, self.last = json_out, quiet, -1.0

    def __call__(self, res: Any, lag: float) -> None:
        if self.json_out:
            print(json.dumps({**res.as_dict(), "lag": lag}, allow_nan=False), flush=True)
        elif not self.quiet and res.time - self.last >= 1.0:
            self.last = res.time
            leader = {0: "human", 1: "robot"}.get(res.leader, "-")
            print(f"t {res.time:.1f} s  C {res.C:.3f}  Ω {res.omega:+.2f}  leader {leader}  lag {lag * 1e3:.1f} ms",
                  flush=True)

    def done(self, summary: dict[str, Any]) -> None:
        from ..output import emit

        def render(console: Any) -> None:
            lat = summary["latency_ms"]
            p50 = "-" if lat["p50"] is None else f"{lat['p50']:.2f}"
            p99 = "-" if lat["p99"] is None else f"{lat['p99']:.2f}"
            console.print(f"robconf live: {summary['steps']} steps published on {summary['out']!r}, "
                          f"latency p50 {p50} ms, p99 {p99} ms")
            if "record" in summary:
                same = "equals" if summary["matches_offline"] else "differs from"
                console.print(f"recorded {summary['record']}: the live score {same} the offline score")

        emit({"summary": summary}, render, json_out=self.json_out, quiet=self.quiet)
        sys.stdout.flush()


def register(app: typer.Typer) -> None:
    app.command(name="live")(live)
