"""Validate the bundled configs on simulated operators (docs/method.md §13; docs/validation/).

For each case study: normal operators (no take-over allowed), poor operators (each episode of
misbehaviour caught within ``--within`` s of its start) and, on normal operators, every fault
kind (frozen, stuck, dropout) on every signal a critical component reads (a take-over within
``health.stale_after`` + 1 s of the fault's start). Prints one Markdown table per case, or
writes ``docs/validation/<case>.md`` with ``--write``.

    python bench/validate_configs.py --seeds 21-40 --write
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import robconf
from robconf.evaluation import evaluate
from robconf.simulation import parse_seeds, simulate

CASES = ("anbot-blasting", "smart-hoist", "teleop", "role-change")
REPO = Path(__file__).resolve().parents[1]
FAULT_SPAN = (20.0, 35.0)


def _roles(case: str, spec: Any, seed: int, operator: str, faults: tuple[str, ...] = ()) -> Any:
    data = simulate(case, seed=seed, duration=60.0, operator=operator, faults=list(faults))
    name = f"{case}-{operator}-s{seed}" + "".join(f" {f}" for f in faults)
    log = robconf.Log.from_data(data, name=name)
    conf = robconf.score(log, spec)
    roles = robconf.roles(conf, spec)
    roles.log = log
    return roles


def fault_list(spec: Any, case: str) -> list[str]:
    """Every fault kind on every signal a critical component watches (a dropout only on a float signal)."""
    probe = simulate(case, seed=0, duration=60.0)
    out = []
    for _, addr in dict.fromkeys((c, a) for c, a in spec.health_watches() if spec.components[c].critical):
        stream, name = addr.split("/", 1)
        name = name.split("[", 1)[0]
        values = probe.streams[stream].signals[name]
        kinds = ("frozen", "stuck") + (("dropout",) if np.issubdtype(np.asarray(values).dtype, np.floating) else ())
        out += [f"{k}={stream}/{name}@{FAULT_SPAN[0]:g}:{FAULT_SPAN[1]:g}" for k in kinds]
    return list(dict.fromkeys(out))


def validate(case: str, seeds: list[int], spec: Any = None, fault_seeds: list[int] | None = None,
             within: float = 5.0) -> dict[str, Any]:
    """Counts for one case: normal operators, poor operators, faults.

    Returns
    -------
    dict
        ``normal`` / ``poor`` / ``faults``: the :class:`~robconf.evaluation.Evaluation` of each set.
    """
    spec = robconf.read_spec(REPO / "configs" / f"{case}.yaml") if spec is None else spec
    normal = evaluate([_roles(case, spec, s, "normal") for s in seeds], within=within)
    poor = evaluate([_roles(case, spec, s, "poor") for s in seeds], within=within)
    faults = fault_list(spec, case)
    fault_logs = [_roles(case, spec, s, "normal", (f,)) for s in (fault_seeds or seeds[:2]) for f in faults]
    fault_eval = evaluate(fault_logs, within=float(spec.health.stale_after) + 1.0)
    return {"normal": normal, "poor": poor, "faults": fault_eval, "fault_list": faults}


def table(case: str, seeds: list[int], result: dict[str, Any], fault_seeds: list[int], command: str) -> str:
    """The validation table of one case, as Markdown."""
    n, p, f = result["normal"].overall, result["poor"].overall, result["faults"].overall
    lines = [
        f"# Validation: configs/{case}.yaml",
        "",
        f"Made by `{command}` (simulated operators, 60 s each; seeds not used for tuning).",
        "",
        "| set | seeds | logs | episodes | caught | missed | false take-overs | latency mean (s) | latency max (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def row(name: str, o: dict[str, Any], which: list[int]) -> str:
        lat = "—" if o["caught"] == 0 else f"{o['latency_mean']:.2f}"
        mx = "—" if o["caught"] == 0 else f"{o['latency_max']:.2f}"
        return (f"| {name} | {which[0]}–{which[-1]} | {o['logs']} | {o['episodes']} | {o['caught']} | {o['missed']} "
                f"| {o['false_takeovers']} | {lat} | {mx} |")

    lines += [row("normal operators", n, seeds), row("poor operators (within 5 s)", p, seeds),
              row("faults on normal operators (within stale_after + 1 s)", f, fault_seeds)]
    lines += ["", "Faults (each on every fault seed): " + ", ".join(f"`{x}`" for x in result["fault_list"]), ""]
    missed = [e for e in result["poor"].episodes + result["faults"].episodes if not e["caught"]]
    if missed:
        lines += ["Missed episodes:", ""] + [f"- {Path(e['log']).name} {e['kind']} at {e['start']:.1f} s"
                                             for e in missed] + [""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--seeds", default="21-40")
    ap.add_argument("--fault-seeds", default="21-22")
    ap.add_argument("--write", action="store_true", help="write docs/validation/<case>.md")
    args = ap.parse_args(argv)
    seeds, fault_seeds = parse_seeds(args.seeds), parse_seeds(args.fault_seeds)
    command = ("python bench/validate_configs.py --seeds " + args.seeds + " --fault-seeds " + args.fault_seeds
               + " --cases " + " ".join(args.cases) + (" --write" if args.write else ""))
    for case in args.cases:
        t0 = time.perf_counter()
        result = validate(case, seeds, fault_seeds=fault_seeds)
        text = table(case, seeds, result, fault_seeds, command)
        print(text, f"\n({time.perf_counter() - t0:.0f} s)\n", file=sys.stdout, flush=True)
        if args.write:
            out = REPO / "docs" / "validation" / f"{case}.md"
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
