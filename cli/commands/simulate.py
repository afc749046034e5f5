"""``robconf simulate``: synthetic logs with ground truth."""

from __future__ import annotations

from typing import Annotated

import typer

from ..options import JsonOpt, QuietOpt, SeedOpt
from ..output import emit, parse_key_values


def simulate(
    scenario: Annotated[str, typer.Argument(help="Scenario name (robconf simulate --list shows them).")] = "",
    output: Annotated[str | None, typer.Option("--output", "-o", help="Output log; '-' writes to stdout.")] = None,
    seed: SeedOpt = 0,
    duration: Annotated[float | None, typer.Option(help="Length of the recording in seconds.")] = None,
    operator: Annotated[str | None, typer.Option(help="normal or poor (case studies, role-change).")] = None,
    param: Annotated[list[str] | None,
                     typer.Option("--set", help="Other scenario option, KEY=VALUE (repeatable).")] = None,
    fault: Annotated[list[str] | None, typer.Option(
        "--fault", help="A sensor fault, repeatable: frozen|stuck|dropout=STREAM/SIGNAL@START:END or "
                        "drift=STREAM:RATE (s per s); recorded in /truth/faults.")] = None,
    subjects: Annotated[int | None, typer.Option(help="simulate study: subjects per condition.")] = None,
    conditions: Annotated[str | None, typer.Option(help="simulate study: normal,poor.")] = None,
    list_: Annotated[bool, typer.Option("--list", help="List the scenarios and their options.")] = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Write a realistic synthetic log of SCENARIO, with ground truth under /truth.

    Scenario-specific options go through --set (robconf simulate --list shows them), e.g. one
    grasp recording per subject and recording: --set subject=3 --set recording=LR.

    Example: robconf simulate grasp-reaction -o reaction.h5 --seed 3 --duration 60
    Example: robconf simulate anbot-blasting -o dead.h5 --fault frozen=robot/operator_force@20:35
    """
    import yaml

    from robconf.exceptions import UsageError
    from robconf.io import Provenance, check_output_path, write_log
    from robconf.simulation import SCENARIOS, scenario_options
    from robconf.simulation import simulate as run

    if list_:
        listing = {name: scenario_options(name) for name in SCENARIOS}

        def render_list(console) -> None:
            for name, opts in listing.items():
                console.print(f"{name}: " + ", ".join(f"{k}={v!r}" for k, v in opts.items()))

        emit(listing, render_list, json_out=json_out, quiet=quiet)
        return
    if not scenario:
        raise UsageError("missing SCENARIO", "robconf simulate", "one of: " + ", ".join(SCENARIOS))
    if output is None:
        raise UsageError("missing output file", "robconf simulate", "give -o FILE")
    if scenario == "study":  # a folder of logs and design.csv (cli/commands/study.py)
        from .study import simulate_study_command

        return simulate_study_command(output, seed, duration, subjects, conditions, param, json_out, quiet)
    check_output_path(output)
    options = {}
    for key, text in parse_key_values(param or [], "--set").items():
        try:
            options[key] = yaml.safe_load(text)
        except (yaml.YAMLError, ValueError) as exc:  # ValueError: an integer of over 4300 digits
            raise UsageError(f"--set {key}: {text[:40]!r} is not a plain value", "robconf simulate",
                             "use a number, a string or a [list]") from exc
    for key, value in (("duration", duration), ("operator", operator)):
        if value is not None:
            options[key] = value
    faults = list(fault or [])
    log = run(scenario, seed=seed, faults=faults, **options)
    parameters = {"scenario": scenario, "seed": seed, **options, **({"faults": faults} if faults else {})}
    write_log(output, log, provenance=Provenance(parameters=parameters), compression="gzip")
    summary = {
        "scenario": scenario,
        "seed": seed,
        "output": output,
        "faults": faults,
        "streams": {
            name: {"samples": int(len(s.time)), "duration_s": float(s.time[-1] - s.time[0]),
                   "signals": sorted(s.signals)}
            for name, s in log.streams.items()
        },
    }

    def render(console):
        console.print(f"wrote {output}: scenario {scenario}, seed {seed}")
        for name, info in summary["streams"].items():
            console.print(f"  {name}: {info['samples']} samples, {info['duration_s']:.1f} s, "
                          + ", ".join(info["signals"]))

    emit(summary, render, json_out=json_out, quiet=quiet, output=output)


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate)
