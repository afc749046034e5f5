"""``robconf --help`` and every ``robconf CMD --help`` start fast (docs/method.md §8).

Heavy libraries are imported only by the commands that run: a fresh interpreter prints the
help of the group and of every command (discovered from the click tree, so a new command is
covered without editing this file) and reports which heavy modules ended up in ``sys.modules``.
pydantic is on the list because typer coerces option values through it: the group's own flags
(``--help``, ``-v``) take a plain path so a command's help does not pay its import.
"""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("scipy", "sklearn", "matplotlib", "pandas", "pylsl", "rosbags", "pyxdf", "h5py", "numpy", "pydantic")

_PROBE = r"""
import json, sys
from typer.main import get_command
from typer.testing import CliRunner
from robconf_cli.main import app

heavy = json.loads(sys.argv[1])
group = get_command(app)
paths, todo = [[]], [([], group)]
while todo:
    prefix, cmd = todo.pop()
    for name, sub in sorted(getattr(cmd, "commands", {}).items()):
        paths.append(prefix + [name])
        todo.append((prefix + [name], sub))
runner = CliRunner()
failed = {}
for path in paths:
    result = runner.invoke(app, path + ["--help"])
    loaded = sorted({m.split(".")[0] for m in sys.modules} & set(heavy))
    if result.exit_code != 0 or loaded:
        failed[" ".join(path) or "(group)"] = {"exit": result.exit_code, "imported": loaded}
        break  # sys.modules only grows: later commands would inherit this one's imports
print(json.dumps({"commands": [" ".join(p) for p in paths], "failed": failed}))
"""


def _probe() -> dict:
    out = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(HEAVY)], capture_output=True, text=True,
                         timeout=300, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_help_of_group_and_every_command_imports_no_heavy_library():
    found = _probe()
    assert {"score", "roles", "calibrate apply", "spec check"} <= set(found["commands"])
    assert found["failed"] == {}, found["failed"]


def test_console_help_in_a_fresh_process_imports_no_heavy_library():
    """The real entry point (``python -m robconf_cli.main``), not the test runner's invocation."""
    code = ("import runpy, sys\n"
            "sys.argv = ['robconf', 'score', '--help']\n"
            "try:\n    runpy.run_module('robconf_cli.main', run_name='__main__')\n"
            "except SystemExit as exc:\n    assert exc.code in (0, None), exc.code\n"
            f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert "Usage" in out.stdout
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_probe_sees_a_heavy_import():
    """The check itself: a command that does import numpy is reported."""
    code = _PROBE.replace("runner.invoke(app, path + [\"--help\"])",
                          "runner.invoke(app, path + [\"--help\"]); __import__('numpy')")
    out = subprocess.run([sys.executable, "-c", code, json.dumps(HEAVY)], capture_output=True, text=True,
                         timeout=300, check=True)
    failed = json.loads(out.stdout.strip().splitlines()[-1])["failed"]
    assert failed == {"(group)": {"exit": 0, "imported": ["numpy"]}}
