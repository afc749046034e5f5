"""``robconf detect-reactions`` from the command line: outputs, figure, calibration on the fly,
bad input, and the real KTH handover recording."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from robconf.io import open_log, write_log
from robconf.logdata import LogData, Stream
from robconf.reactions import COLUMNS


def sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * u)


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory) -> Path:
    from robconf.simulation import simulate

    path = tmp_path_factory.mktemp("sim") / "gr.h5"
    write_log(path, simulate("grasp-reaction", seed=2, duration=60.0))
    return path


def force_log(path: Path, force: np.ndarray, fs: float = 100.0, meta: dict | None = None,
              extra: dict | None = None) -> Path:
    t = np.arange(len(force)) / fs
    signals = {"force": np.asarray(force, dtype=np.float64), **(extra or {})}
    write_log(path, LogData(streams={"grip": Stream(time=t, signals=signals, units={"force": "N"})},
                            meta=meta if meta is not None else {"grasp_force_signal": "grip/force"}))
    return path


def one_reaction(n=1200, fs=100.0, at=5.0, base=10.0, amp=5.0, seed=0):
    t = np.arange(n) / fs
    rng = np.random.default_rng(seed)
    return base + rng.normal(0, 0.05, n) + amp * (smooth((t - at) / 0.1) - smooth((t - at - 1.0) / 0.3))


# --------------------------------------------------------------------------- normal runs
def test_detects_scores_and_writes_the_table(cli, sim_log, tmp_path):
    before = sha(sim_log)
    out = tmp_path / "out.h5"
    res = cli("detect-reactions", sim_log, "-o", out, "--score", "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert sha(sim_log) == before
    assert summary["signal"] == "grip/force" and summary["signal_source"] == "/meta attr grasp_force_signal"
    assert summary["robot_force"] == "robot/F_R" and summary["human_force"] == "robot/F_H"
    assert summary["score"]["recall"] >= 0.9 and summary["score"]["precision"] >= 0.9
    assert summary["result"] == "reactions found"
    with open_log(out) as r:
        table = r.read_table("/reactions")
        attrs = r.group_attrs("/reactions")
        truth = r.read_table("/truth/reactions")
        assert r.has("/streams/grip/force")  # the input's content is carried over
    assert list(table) == list(COLUMNS)
    assert list(table)[:9] == ["onset", "peak_time", "end", "baseline", "peak", "increase", "increase_pct",
                               "latency", "kind"]
    assert len(table["onset"]) == summary["count"] > 0
    assert set(table["kind"]) <= {"unexpected", "human_initiated", "unknown"}
    assert attrs["signal"] == "grip/force" and attrs["found"] == 1
    assert json.loads(attrs["parameters"])["k"] == 4.0
    assert "command" in attrs and "inputs" in attrs and "created" in attrs
    assert json.loads(attrs["score"])["matched"] == summary["score"]["matched"]
    assert [s["kind"] for s in json.loads(attrs["summary"])] == ["unexpected", "human_initiated", "unknown"]
    # every true event was matched within 100 ms by some row
    assert np.all(np.min(np.abs(table["onset"][:, None] - truth["onset"][None, :]), axis=0) <= 0.1)


def test_human_view_and_verbose_print_every_default(cli, sim_log, tmp_path):
    res = cli("detect-reactions", sim_log, "-o", tmp_path / "o.h5", "--verbose")
    assert res.exit_code == 0, res.output
    text = res.output
    for name in ("noise_sd", "min_increase_used", "k x noise_sd", "baseline_window", "max_latency", "cutoff",
                 "min_increase_pct", "robot_change", "human_change", "summary (thesis Table 3.7"):
        assert name in text, name
    quiet = cli("detect-reactions", sim_log, "-o", tmp_path / "q.h5", "--quiet")
    assert quiet.exit_code == 0 and quiet.output == ""


def test_options_change_the_result(cli, sim_log, tmp_path):
    a = json.loads(cli("detect-reactions", sim_log, "-o", tmp_path / "a.h5", "--json").stdout)
    b = json.loads(cli("detect-reactions", sim_log, "-o", tmp_path / "b.h5", "--json", "--robot-force", "none",
                       "--human-force", "none").stdout)
    assert a["count"] == b["count"]
    assert {e["kind"] for e in b["events"]} == {"unknown"}
    c = json.loads(cli("detect-reactions", sim_log, "-o", tmp_path / "c.h5", "--json", "--min-increase", "1000").stdout)
    assert c["count"] == 0 and c["result"] == "no reaction found"
    d = json.loads(cli("detect-reactions", sim_log, "-o", tmp_path / "d.h5", "--json", "--causal").stdout)
    assert d["thresholds"]["causal"] is True and d["count"] == a["count"]


def test_plot_like_fig_3_14(cli, sim_log, tmp_path):
    fig_path = tmp_path / "reactions.png"
    res = cli("detect-reactions", sim_log, "-o", tmp_path / "o.h5", "--plot", fig_path, "--plot-window", "10:30")
    assert res.exit_code == 0, res.output
    assert fig_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = tmp_path / "r.svg"
    assert cli("detect-reactions", sim_log, "-o", tmp_path / "o2.h5", "--plot", svg).exit_code == 0
    assert svg.read_text().lstrip().startswith("<?xml")


def test_plot_function_marks_onsets_and_peaks():
    from robconf.plotting.reactions import plot_reactions
    from robconf.reactions import ReactionDetector
    from robconf.simulation import simulate

    log = simulate("grasp-reaction", seed=3, duration=30.0)
    g, r = log.streams["grip"], log.streams["robot"]
    res = ReactionDetector().detect(g.time, g.signals["force"], human=(r.time, r.signals["F_H"]),
                                    robot=(r.time, r.signals["F_R"]))
    fig, axes = plot_reactions(g.time, g.signals["force"], res.table, filtered=res.filtered,
                               filtered_time=res.filtered_time, human=(r.time, r.signals["F_H"]),
                               robot=(r.time, r.signals["F_R"]), robot_events=res.robot_events,
                               human_events=res.human_events, truth=log.truth["reactions"].columns)
    assert len(axes) == 3
    gids = [a.get_gid() for ax in axes for a in ax.get_lines()]
    n_onsets = sum(1 for gid in gids if gid and gid.startswith("onset:"))
    assert n_onsets == 3 * len(res)
    peak = [a for a in axes[0].get_lines() if a.get_gid() == "peak"][0]
    np.testing.assert_allclose(peak.get_xdata(), res.table["peak_time"])
    assert "truth" in gids and "robot-change" in gids and "filtered" in gids
    fig2, axes2 = plot_reactions(g.time, g.signals["force"], {c: [] for c in COLUMNS})
    assert len(axes2) == 1
    import matplotlib.pyplot as plt

    plt.close(fig)
    plt.close(fig2)


def test_no_reaction_found_is_an_explicit_empty_result(cli, tmp_path):
    rng = np.random.default_rng(0)
    log = force_log(tmp_path / "flat.h5", 10 + rng.normal(0, 0.05, 1500))
    out = tmp_path / "o.h5"
    res = cli("detect-reactions", log, "-o", out)
    assert res.exit_code == 0, res.output
    assert "no reaction found" in res.output
    with open_log(out) as r:
        table = r.read_table("/reactions")
        attrs = r.group_attrs("/reactions")
    assert all(len(v) == 0 for v in table.values()) and list(table) == list(COLUMNS)
    assert attrs["found"] == 0 and attrs["result"] == "no reaction found"


def test_constant_signal_is_an_empty_result(cli, tmp_path):
    log = force_log(tmp_path / "const.h5", np.full(1500, 3.0))
    res = cli("detect-reactions", log, "-o", tmp_path / "o.h5", "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["count"] == 0 and any("constant" in n for n in summary["notes"])


def test_invert_for_a_sensor_reading_negative(cli, tmp_path):
    log = force_log(tmp_path / "neg.h5", -one_reaction())
    plain = json.loads(cli("detect-reactions", log, "-o", tmp_path / "a.h5", "--json").stdout)
    inv = json.loads(cli("detect-reactions", log, "-o", tmp_path / "b.h5", "--json", "--invert").stdout)
    # without --invert the only rise is the way back from the fall: the note says so; with it, never
    assert any("invert=True analyses them" in n for n in plain["notes"])
    assert not any("invert" in n for n in inv["notes"])
    assert inv["count"] == 1 and abs(inv["events"][0]["onset"] - 5.0) < 0.04
    assert inv["events"][0]["baseline"] == pytest.approx(10.0, abs=0.1)


def test_default_signal_is_calibrated_grip_force(cli, tmp_path):
    """/calibrated/grip/force wins over the /meta attr (the documented default)."""
    from robconf.io import Provenance, write_result

    log = force_log(tmp_path / "raw.h5", np.full(1200, 2.0))
    cal = tmp_path / "cal.h5"
    with open_log(log) as reader, write_result(reader, cal, provenance=Provenance()) as out:
        out.write_group("calibrated/grip", {"time": np.arange(1200) / 100.0, "force": one_reaction()})
    res = json.loads(cli("detect-reactions", cal, "-o", tmp_path / "o.h5", "--json").stdout)
    assert res["signal"] == "/calibrated/grip/force" and res["signal_source"] == "default"
    assert res["count"] == 1


def test_in_place_replaces_only_the_reactions_group(cli, sim_log, tmp_path):
    import shutil

    log = tmp_path / "inplace.h5"
    shutil.copy(sim_log, log)
    assert cli("detect-reactions", log, "-o", log, "--in-place").exit_code == 0
    assert cli("detect-reactions", log, "-o", log, "--in-place", "--k", "5").exit_code == 0
    with open_log(log) as r:
        assert json.loads(r.group_attrs("/reactions")["parameters"])["k"] == 5.0
        assert r.has("/truth/reactions") and r.has("/streams/robot/F_R")


def test_pipe_from_stdin_to_stdout(sim_log, tmp_path):
    proc = run_cli("detect-reactions", "-", "-o", "-", "--quiet", input=sim_log.read_bytes())
    assert proc.returncode == 0, proc.stderr.decode()
    out = tmp_path / "piped.h5"
    out.write_bytes(proc.stdout)
    with open_log(out) as r:
        assert len(r.read_table("/reactions")["onset"]) > 0


# --------------------------------------------------------------------------- calibration on the fly
def _calibration_file(path: Path, shape=(4, 4), model="linear", a=0.05) -> Path:
    from robconf.calibration import Calibration

    z = np.zeros(shape)
    Calibration(offset=z, noise=z, gain=np.ones(shape), dead=z.astype(bool), hot=z.astype(bool),
                force_model=model, force_coef=np.array([a, 1.0])).save(path)
    return path


def test_calibration_computes_the_force_from_raw_pressure(cli, tmp_path):
    force = one_reaction()
    # 16 cells, linear model F = 0.05·Σp: each cell holds F / (16·0.05) counts
    cells = np.clip(np.round(force / (16 * 0.05)), 0, 127).astype(np.uint8)
    raw = np.repeat(cells[:, None, None], 4, axis=1).repeat(4, axis=2)
    t = np.arange(len(force)) / 100.0
    log = tmp_path / "raw.h5"
    grip = Stream(time=t, signals={"pressure": raw}, attrs={"cell_max": 127, "wrap_axis": 2})
    write_log(log, LogData(streams={"grip": grip}))
    cal = _calibration_file(tmp_path / "cal.h5")
    res = cli("detect-reactions", log, "-o", tmp_path / "o.h5", "--calibration", cal, "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["signal"] == "grip/pressure"
    assert summary["count"] == 1 and abs(summary["events"][0]["onset"] - 5.0) < 0.05
    assert summary["events"][0]["baseline"] == pytest.approx(10.0, abs=0.5)  # counts quantise F to 0.8 N
    # a calibration for another sensor shape, or one without a force model, is bad input (exit 3)
    for bad in (_calibration_file(tmp_path / "c8.h5", shape=(8, 8)),
                _calibration_file(tmp_path / "cn.h5", model="none")):
        out = tmp_path / "never.h5"
        r = cli("detect-reactions", log, "-o", out, "--calibration", bad)
        assert r.exit_code == 3, r.output
        assert r.stderr.startswith("error: ") and len(r.stderr.strip().splitlines()) == 1
        assert not out.exists()


# --------------------------------------------------------------------------- bad input
def _bad(cli, args, code, needle, tmp_path, inputs=()):
    out = tmp_path / "never.h5"
    before = {p: sha(p) for p in inputs}
    res = cli("detect-reactions", *args, "-o", out)
    assert res.exit_code == code, (res.exit_code, res.output)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert needle in lines[0], lines[0]
    assert "Traceback" not in res.output
    assert not out.exists()
    assert {p: sha(p) for p in inputs} == before


def test_missing_signal(cli, sim_log, tmp_path):
    _bad(cli, [sim_log, "--signal", "grip/nope"], 3, "missing signal 'grip/nope'", tmp_path, [sim_log])


def test_no_grasp_force_signal_to_use(cli, tmp_path):
    log = force_log(tmp_path / "nometa.h5", one_reaction(), meta={})
    _bad(cli, [log], 2, "no grasp-force signal", tmp_path, [log])


def test_all_nan_signal(cli, tmp_path):
    log = force_log(tmp_path / "nan.h5", np.full(1200, np.nan))
    _bad(cli, [log], 3, "every sample is NaN", tmp_path, [log])


def test_log_shorter_than_the_baseline_window(cli, tmp_path):
    log = force_log(tmp_path / "short.h5", np.full(80, 5.0))
    _bad(cli, [log], 3, "shorter than the baseline window", tmp_path, [log])


def test_negative_k(cli, sim_log, tmp_path):
    _bad(cli, [sim_log, "--k", "-2"], 2, "--k must be a number > 0, got -2.0 (--k)", tmp_path, [sim_log])


@pytest.mark.parametrize("args,needle", [
    (["--max-latency", "0"], "--max-latency must be a number > 0, got 0.0"),
    (["--baseline-window", "-1"], "--baseline-window must be a number > 0"),
    (["--min-increase-pct", "-5"], "--min-increase-pct must be a number ≥ 0"),
    (["--tolerance", "0"], "--tolerance must be a number > 0"),
    (["--release-pct", "150"], "--release-pct must be a number in (0, 100], got 150.0"),
    (["--plot", "fig.gif"], "unknown figure format"),
    (["--plot", "nodir/fig.png"], "figure folder does not exist"),
    (["--plot-window", "5:1"], "--plot-window must be (t0, t1) with t0 < t1, got (5.0, 1.0)"),
    (["--plot-window", "a:b"], "--plot-window expects T0:T1, got 'a:b'"),
])
def test_bad_options_are_usage_errors(cli, sim_log, tmp_path, args, needle):
    _bad(cli, [sim_log, *args], 2, needle, tmp_path, [sim_log])


def test_score_without_truth(cli, tmp_path):
    log = force_log(tmp_path / "notruth.h5", one_reaction())
    _bad(cli, [log, "--score"], 3, "no /truth/reactions", tmp_path, [log])


def test_output_folder_missing(cli, sim_log, tmp_path):
    res = cli("detect-reactions", sim_log, "-o", tmp_path / "nodir" / "o.h5")
    assert res.exit_code == 2 and res.stderr.startswith("error: output folder does not exist")


def test_not_a_log(cli, tmp_path):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    _bad(cli, [junk], 3, "", tmp_path, [junk])


def test_two_column_grasp_signal(cli, tmp_path):
    log = force_log(tmp_path / "vec.h5", one_reaction(), extra={"xy": np.zeros((1200, 2))})
    _bad(cli, [log, "--signal", "grip/xy"], 3, "one value per sample", tmp_path, [log])


# --------------------------------------------------------------------------- the real handover (KTH)
# Onsets read off the recording by eye. How: the grip forces (−Fz of the giver's and the
# taker's sensor, 120 Hz) were plotted raw, sample by sample, in 1–2.6 s windows with a 0.1 s
# grid around each transition (PNG, viewed at full size). The onset is where the main
# transition leaves the steady level: a light first contact of a few newtons before the
# grasp proper, or a slow sag of the held grip before the hand lets go, is not it.
#   giver:  holds ~17.5 N, release begins 0.45 s (sag from 0.42 s, steep from 0.52 s, at rest by 0.80 s);
#           at rest ~0.2 N, light contact below 1 N from 1.74 s, grasp rises from 1.82 s (22.8 N at 2.17 s);
#           holds ~18.3 N, release begins 3.07 s (at rest by 3.60 s).
#   taker:  at rest ~0.3 N, light contact to ~2 N from 3.08 s, grasp rises from 3.25 s (38 N at 3.8 s);
#           sags from 35 N at 4.8 s to 29 N at 5.4 s, release begins 5.42 s (under 2 N by 6.0 s).
KTH_EYE = {
    "giver": [("fall", 0.45), ("rise", 1.82), ("fall", 3.07)],
    "taker": [("rise", 3.25), ("fall", 5.42)],
}


@pytest.fixture
def kth_log(external_data, tmp_path) -> Path:
    folder = external_data / "kth-handover"
    streams = {}
    for who in ("giver", "taker"):
        data = np.loadtxt(folder / f"Wrench_{who}_saved.csv", delimiter=",", skiprows=1)
        t = np.arange(len(data)) / 120.0
        names = ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]
        streams[who] = Stream(time=t, signals={n: data[:, i] for i, n in enumerate(names)},
                              units={n: ("N" if n.startswith("F") else "N*m") for n in names})
    path = tmp_path / "kth.h5"
    write_log(path, LogData(streams=streams, meta={"notes": "KTH handover, grip force = -Fz"}))
    return path


@pytest.mark.parametrize("who", ["giver", "taker"])
def test_kth_handover_grasps_and_releases(cli, kth_log, tmp_path, who):
    res = cli("detect-reactions", kth_log, "--signal", f"{who}/Fz", "--invert", "--releases",
              "-o", tmp_path / f"{who}.h5", "--json")
    assert res.exit_code == 0, res.output
    events = json.loads(res.stdout)["events"]
    found = [(e["direction"], e["onset"]) for e in events]
    assert [d for d, _ in found] == [d for d, _ in KTH_EYE[who]], found
    for (d, onset), (_, eye) in zip(found, KTH_EYE[who]):
        assert abs(onset - eye) <= 0.1, (who, d, onset, eye)
    for e in events:
        assert e["kind"] == "unknown"  # no robot in a human-human handover
        if e["direction"] == "rise":
            assert e["increase"] > 15.0
        else:
            assert e["increase"] < -15.0 and e["increase_pct"] < -90.0
