"""``robconf replay LOG --lsl``: publish a log's streams on Lab Streaming Layer in (sped-up) real time."""

from __future__ import annotations

import signal
import threading
from typing import Annotated, Any

import typer

from ..options import JsonOpt, LogArg, QuietOpt


def replay(
    log: LogArg,
    lsl: Annotated[bool, typer.Option("--lsl", help="Publish on LSL (one outlet per stream).")] = False,
    speed: Annotated[float, typer.Option("--speed", help="Recording seconds per second (10: ten times faster).")] = 1.0,
    streams: Annotated[list[str] | None, typer.Option(
        "--stream", help="Publish only this stream (repeatable; default all).")] = None,
    wait: Annotated[float, typer.Option(
        "--wait", help="Seconds to wait for an inlet to connect before publishing.")] = 0.0,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Publish LOG's streams on LSL as a robot would, so robconf live has a source without a robot.

    Each stream becomes an outlet of its name with one channel per scalar signal and per
    element of a vector signal (labels name[0], name[1], ...). Samples keep the log's spacing
    and are sent --speed times faster than recorded. Ctrl-C or SIGTERM stop early.

    Example: robconf replay run.h5 --lsl --speed 10
    """
    from robconf import read_log
    from robconf.exceptions import UsageError
    from robconf.live import replay as publish

    from ..output import emit

    if not lsl:
        raise UsageError("replay publishes on Lab Streaming Layer only", "robconf replay", "give --lsl")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    summary = publish(read_log(log), speed=speed, streams=streams, wait=wait, stop=stop.is_set)

    def render(console: Any) -> None:
        sent = ", ".join(f"{name} {n}" for name, n in summary["streams"].items())
        console.print(f"robconf replay: published {sent} samples at {speed:g}x")

    emit(summary, render, json_out=json_out, quiet=quiet)


def register(app: typer.Typer) -> None:
    app.command("replay")(replay)
