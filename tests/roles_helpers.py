"""Helpers for the confidence, roles and online tests: logs in memory, and logs with a /confidence
group written without `robconf score`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SPEC_TEXT = (REPO / "configs" / "role-change.yaml").read_text()
PATH = np.array([[0.0, 0.5], [0.8, 0.5], [0.8, 0.0], [0.0, 0.0], [0.0, 0.5]])


def distance(points: np.ndarray) -> np.ndarray:
    """Plain distance from points to the role-change path (independent of robconf)."""
    best = np.full(len(points), np.inf)
    for a, b in zip(PATH[:-1], PATH[1:]):
        d = b - a
        u = np.clip(((points - a) @ d) / (d @ d), 0, 1)
        q = a + u[:, None] * d
        best = np.minimum(best, np.hypot(*(points - q).T))
    return best


def write_scored(path: Path, time: np.ndarray, C: np.ndarray, *, phi=None, components=("accuracy",),
                 loss=None, spec_text: str | None = SPEC_TEXT, base_log=None) -> Path:
    """A log holding a /confidence group, as `robconf score` would write it."""
    from robconf.io import Provenance, open_log, write_log, write_result
    from robconf.logdata import LogData, Stream

    time = np.asarray(time, dtype=float)
    if base_log is None:
        base_log = path.with_suffix(".base.h5")
        robot = Stream(time=np.arange(0, time[-1] + 0.1, 0.01), signals={})
        robot.signals["blast_button"] = np.ones(len(robot.time), dtype=np.uint8)
        write_log(base_log, LogData(streams={"robot": robot}, meta={"scenario": "test"}))
    phi = np.asarray(C, dtype=float)[:, None] if phi is None else np.asarray(phi, dtype=float)
    if loss is None:
        loss = 1.0 - phi  # one critical component: C = φ, so the loss is 1 − φ
    with open_log(base_log) as reader, write_result(reader, path, provenance=Provenance(task_spec=spec_text)) as out:
        out.write_group("confidence", {
            "time": time, "C": np.asarray(C, dtype=float), "phi": phi,
            "critical": np.ones(phi.shape[1], dtype=bool), "loss": loss,
        }, attrs={"components": list(components)})
    return path


def score_role_change(sim_path: Path, out: Path) -> Path:
    """Score a simulated role-change log by a plain re-implementation of configs/role-change.yaml."""
    from robconf.io import open_log

    with open_log(sim_path) as reader:
        t, pts = reader.read_signal("robot/blast_point")
        _, button = reader.read_signal("robot/blast_button")
    grid = t[0] + np.arange(int(np.floor((t[-1] - t[0]) / 0.1 + 1e-9)) + 1) * 0.1
    k = np.searchsorted(t, grid, side="right") - 1
    d = distance(pts[k])
    on = button[k] > 0.5
    pen = 0.02 * np.clip((d - 0.03) / 0.03, 0, 1)
    rew = 0.005 * np.clip((0.03 - d) / 0.02, 0, 1)
    phi = np.empty(len(grid))
    phi[0] = 1.0
    for i in range(1, len(grid)):
        phi[i] = min(1.0, max(0.0, phi[i - 1] + on[i] * (rew[i] - pen[i])))
    return write_scored(out, grid, phi, components=("blasting_path_accuracy",), base_log=sim_path)


def log_of(signals: dict, meta: dict | None = None):
    """An in-memory :class:`robconf.Log` of ``{"stream/signal": (time, values)}``.

    The signals of one stream must share their time (as in a log file).
    """
    from robconf import Log

    streams: dict[str, dict] = {}
    for address, (time, values) in signals.items():
        stream, _, name = address.partition("/")
        content = streams.setdefault(stream, {"time": np.asarray(time, dtype=float)})
        np.testing.assert_array_equal(content["time"], time, err_msg=f"{address}: one time per stream")
        content[name] = values
    return Log.from_streams(streams, meta=meta)
