"""How fast and how lean robconf refuses the hostile corpus (tests/bad_inputs).

Prints, per command, the number of corpus cases, the slowest refusal (seconds) and the
largest peak resident memory of a refusal (MB, the loaded libraries included), and the same for the memory
bombs (a 4 GB gzip chunk in a 4 MB file, a 5e14-byte declared signal, ...). Each case runs in
a child forked from tests/bad_inputs/runner.py, exactly as the test suite runs it.

    python bench/bench_safety.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

from bad_inputs.make_corpus import CASES, write_corpus  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="robconf-bench-safety-") as tmp:
        start = time.monotonic()
        folder = write_corpus(tmp)
        print(f"corpus: {len(CASES)} cases, generated in {time.monotonic() - start:.1f} s")
        runner = subprocess.Popen([sys.executable, str(REPO / "tests" / "bad_inputs" / "runner.py")],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert json.loads(runner.stdout.readline())["ready"]
        per_command: dict[str, list[dict]] = defaultdict(list)
        bombs = []
        start = time.monotonic()
        for case in CASES:
            argv = [a.replace("{d}", str(folder)) for a in case.argv]
            req = {"argv": argv, "cwd": str(folder), "stdin": str(folder / case.stdin) if case.stdin else None,
                   "timeout": 60}
            runner.stdin.write(json.dumps(req) + "\n")
            runner.stdin.flush()
            res = json.loads(runner.stdout.readline())
            baseline = res["baseline_rss_mb"]
            res["ok"] = res["code"] == case.code
            per_command[case.command].append(res)
            if "bomb" in case.id or "huge" in case.id:
                bombs.append((case.id, res))
        total = time.monotonic() - start
        runner.stdin.close()
        runner.wait()
    print(f"all cases: {total:.1f} s ({total / len(CASES) * 1000:.0f} ms per case)")
    print(f"peak resident memory of the runner with every library loaded: {baseline:.0f} MB")
    print(f"{'command':22s} {'cases':>5s} {'as expected':>11s} {'slowest s':>9s} {'peak MB':>8s}")
    for command, results in sorted(per_command.items()):
        print(f"{command:22s} {len(results):5d} {sum(r['ok'] for r in results):11d} "
              f"{max(r['seconds'] for r in results):9.2f} {max(r['max_rss_mb'] for r in results):8.0f}")
    print("memory bombs:")
    for case_id, res in bombs:
        print(f"  {case_id:38s} exit {res['code']}  {res['seconds']:.2f} s  peak {res['max_rss_mb']:.0f} MB")


if __name__ == "__main__":
    main()
