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
    seeds: Annotated[str | None, typer.Option(
        "--seeds", help="Several seeds (1-10, 1,3,5-7): one log each; -o is a template with {seed} "
                        "(and {operator}, {scenario}), e.g. -o 'logs/{operator}-{seed}.h5'.")] = None,
    duration: Annotated[float | None, typer.Option(help="Length of the recording in seconds.")] = None,
    operator: Annotated[str | None, typer.Option(help="normal or poor (case studies, role-change).")] = None,
    param: Annotated[list[str] | None,
                     typer.Option("--set", help="Other scenario option, KEY=VALUE (repeatable).")] = None,
    fault: Annotated[list[str] | None, typer.Option(
        "--fault", help="A sensor fault, repeatable: frozen|stuck|dropout=STREAM/SIGNAL@START:END or "
                        "drift=STREAM:RATE (s per s); recorded in /truth/faults.")] = None,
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
    from robconf.simulation import SCENARIOS, parse_seeds, scenario_options, seed_outputs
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
    if seeds is None:
        check_output_path(output)
        jobs = [(seed, output)]
    else:
        if seed != 0:
            raise UsageError("--seed and --seeds together", "robconf simulate", "give one of them")
        if output == "-":
            raise UsageError("--seeds writes several logs, not one to stdout (-o -)", "robconf simulate",
                             "e.g. -o 'logs/{operator}-{seed}.h5'")
        chosen = parse_seeds(seeds)
        paths = seed_outputs(output, scenario, chosen, options)
        for path in paths:  # every output checked before the first log is written
            check_output_path(path)
        jobs = list(zip(chosen, paths, strict=True))
    written = []
    for one_seed, path in jobs:
        log = run(scenario, seed=one_seed, faults=faults, **options)
        parameters = {"scenario": scenario, "seed": one_seed, **options, **({"faults": faults} if faults else {})}
        write_log(path, log, provenance=Provenance(parameters=parameters), compression="gzip")
        written.append({
            "seed": one_seed,
            "output": path,
            "subject": log.meta.get("subject"),
            "streams": {
                name: {"samples": int(len(s.time)), "duration_s": float(s.time[-1] - s.time[0]),
                       "signals": sorted(s.signals)}
                for name, s in log.streams.items()
            },
        })
    if seeds is None:
        summary = {"scenario": scenario, "seed": seed, "output": output, "faults": faults,
                   "streams": written[0]["streams"]}
    else:
        summary = {"scenario": scenario, "seeds": [w["seed"] for w in written], "faults": faults, "logs": written}

    def render(console):
        for w in written:
            console.print(f"wrote {w['output']}: scenario {scenario}, seed {w['seed']}")
            if seeds is None:
                for name, info in w["streams"].items():
                    console.print(f"  {name}: {info['samples']} samples, {info['duration_s']:.1f} s, "
                                  + ", ".join(info["signals"]))

    emit(summary, render, json_out=json_out, quiet=quiet, output=output)


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate)
