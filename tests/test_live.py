"""robconf live / robconf replay on Lab Streaming Layer, kept on 127.0.0.1.

liblsl reads its configuration when pylsl is imported, so this module points ``LSLAPICFG`` at
a loopback-only file (unique session id) before anything imports pylsl; the subprocesses
inherit it. ``test_end_to_end`` runs live and replay under strace and checks that no packet
goes to a multicast or non-loopback address.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robconf.live import write_loopback_config

_CFG_DIR = Path(tempfile.mkdtemp(prefix="robconf-lsl-"))
_CFG = write_loopback_config(_CFG_DIR / "lsl_api.cfg", session_id=f"robconf-test-{uuid.uuid4().hex}")
with _CFG.open("a") as _f:
    _f.write("\n[log]\nlevel = -2\n")  # liblsl's own INFO lines off
os.environ["LSLAPICFG"] = str(_CFG)

import pylsl  # noqa: E402  - after LSLAPICFG, on purpose

from robconf import read_log, read_spec, roles, score  # noqa: E402
from robconf.exceptions import DataError, UsageError  # noqa: E402
from robconf.live import (  # noqa: E402
    LiveSession,
    channel_signals,
    check_channels,
    outlet_channels,
    parse_inputs,
    parse_maps,
    spec_streams,
)

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "configs" / "role-change.yaml"
ROBOT_CHANNELS = ["blast_button", "blast_point[0]", "blast_point[1]", "operator_force"]


# --------------------------------------------------------------------------- mapping, no LSL
def test_channel_labels_name_signals_as_the_importers_do():
    labels = ["F[1]", "F[0]", "F[2]", "grip force", None, "x[0]", "x[2]"]
    got = channel_signals(labels, "ft")
    assert got == {"F": [1, 0, 2], "grip_force": [3], "ch4": [4], "x_0": [5], "x_2": [6]}


def test_map_by_label_and_number_overrides_the_labels():
    labels = ["fx", "fy", "fz", "t"]
    got = channel_signals(labels, "ft", {"ft/F_H": ["fx", "fy", "2"], "other/F": ["0"]})
    assert got["F_H"] == [0, 1, 2] and got["t"] == [3] and "F" not in got
    with pytest.raises(DataError, match=r"no channel 'fq'.*fx, fy, fz, t"):
        channel_signals(labels, "ft", {"ft/F_H": ["fq"]})
    with pytest.raises(DataError, match="no channel '7'"):
        channel_signals(labels, "ft", {"ft/F_H": ["7"]})


def test_inputs_and_maps_parse_or_fail_as_usage():
    assert spec_streams(read_spec(SPEC)) == ["robot"]
    assert parse_inputs(["robot=Kuka"], ["robot", "grip"]) == {"robot": "Kuka", "grip": "grip"}
    assert parse_maps(["robot/F_H=fx, fy,fz"]) == {"robot/F_H": ["fx", "fy", "fz"]}
    for bad in (["robot"], ["=x"], ["a/b=x'"]):
        with pytest.raises(UsageError):
            parse_inputs(bad, [])
    for bad in (["F_H=fx"], ["robot/F_H="], ["robot/F_H=a,,b"]):
        with pytest.raises(UsageError):
            parse_maps(bad)


def test_channel_count_checked_against_the_spec():
    spec = read_spec(SPEC)
    check_channels(spec, "robot", channel_signals(ROBOT_CHANNELS, "robot"), "here")  # fits
    with pytest.raises(DataError, match=r"has 3 channel\(s\) but observation 'path_dev' measures .* 2-D path"):
        check_channels(spec, "robot", {"blast_point": [0, 1, 2], "blast_button": [3], "operator_force": [4]}, "here")
    with pytest.raises(DataError, match=r"no channel for robot/blast_button.*signals found: blast_point"):
        check_channels(spec, "robot", {"blast_point": [0, 1], "operator_force": [2]}, "here")


# --------------------------------------------------------------------------- helpers
def _outlet(name: str, labels: list[str], source_id: str | None = None, rate: float = 100.0) -> pylsl.StreamOutlet:
    info = pylsl.StreamInfo(name, "robconf-test", len(labels), rate, pylsl.cf_double64,
                            source_id or f"test:{name}:{uuid.uuid4().hex}")
    chans = info.desc().append_child("channels")
    for lab in labels:
        chans.append_child("channel").append_child_value("label", lab)
    return pylsl.StreamOutlet(info)


def _on_path(k: int) -> list[float]:
    """A blasting sample on the path's top edge, button pressed, a live (changing) handlebar force."""
    return [1.0, 0.001 * (k % 800), 0.5, 10.0 + 0.01 * (k % 7)]


def _session(spec, stale_after: float = 5.0) -> LiveSession:
    return LiveSession(spec, f"robconf-{uuid.uuid4().hex[:8]}", scorer_delay=stale_after,
                       inlet_timeout=stale_after).open({"robot": "robot"}, timeout=5)


def _poll_for(session: LiveSession, seconds: float) -> list:
    out, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        out.extend(session.poll())
        time.sleep(0.002)
    return out


def _push(outlet, ks, t_of) -> None:
    for k in ks:
        outlet.push_sample(_on_path(k), t_of(k))


# --------------------------------------------------------------------------- in-process sessions
def test_clock_jump_is_rebased_with_a_warning(caplog):
    spec = read_spec(SPEC)
    out = _outlet("robot", ROBOT_CHANNELS)
    session = _session(spec)
    t0 = pylsl.local_clock()
    _push(out, range(50), lambda k: t0 + 0.01 * k)
    _poll_for(session, 0.3)
    # the source clock jumps back 30 s, then ahead 100 s
    _push(out, range(50, 100), lambda k: t0 - 30 + 0.01 * k)
    _poll_for(session, 0.3)
    _push(out, range(100, 150), lambda k: t0 + 70 + 0.01 * k)
    _poll_for(session, 0.3)
    inlet = session.inlets[0]
    (_, back), (_, ahead) = inlet.jumps  # measured against the arrivals (the polls between pushes)
    assert -31.5 < back < -30 and 98.5 < ahead < 100
    assert f"clock jumped back by {-back:.3f} s" in caplog.text
    assert f"clock jumped ahead by {ahead:.3f} s" in caplog.text
    times = np.array(inlet.times)
    assert len(times) == 150 and np.all(np.diff(times) > 0)
    # after re-basing the stream continues with its own spacing
    np.testing.assert_allclose(np.diff(times[51:100]), 0.01, atol=1e-9)
    assert times[-1] - times[0] < 10  # not 70 s ahead, not 30 s back
    session.outlet = None


def test_silent_inlet_is_reported_steps_go_on_and_a_restarted_outlet_is_picked_up(caplog):
    spec = read_spec(SPEC)
    source_id = f"test:robot:{uuid.uuid4().hex}"
    out = _outlet("robot", ROBOT_CHANNELS, source_id)
    session = _session(spec, stale_after=0.3)
    t0 = pylsl.local_clock()
    _push(out, range(50), lambda k: t0 + 0.01 * k)
    first = _poll_for(session, 0.2)
    assert first and all(s.time < t0 + 0.5 for s in first)
    silent = _poll_for(session, 1.0)  # nothing sent: stale after 0.3 s, the grid steps on the LSL clock
    assert "no sample for" in caplog.text and session.inlets[0].stale
    assert silent and silent[-1].time > t0 + 0.5 + 0.3
    assert all(s.observations["blasting"] == 1.0 for s in silent)  # the last value holds
    del out  # the source goes away and comes back with the same source id
    time.sleep(0.3)
    out = _outlet("robot", ROBOT_CHANNELS, source_id)
    t1 = pylsl.local_clock()
    deadline = time.monotonic() + 10
    while not session.inlets[0].times[-1] > t1 and time.monotonic() < deadline:
        _push(out, range(5), lambda k: pylsl.local_clock())
        _poll_for(session, 0.1)
    assert session.inlets[0].times[-1] > t1, "the restarted outlet was not picked up"
    assert "samples again" in caplog.text and not session.inlets[0].stale
    assert session.inlets[0].stale_spans and session.inlets[0].stale_spans[0][1] > t1 - 0.01


def test_cli_no_such_stream_names_what_was_found(cli):
    decoy = _outlet(f"decoy{uuid.uuid4().hex[:6]}", ["a"])
    res = cli("live", "--task", SPEC, "--in", "robot=nosuchstream", "--timeout", "1")
    assert res.exit_code == 3, res.output
    assert "error: no LSL stream named or typed 'nosuchstream' within 1 s" in res.output
    assert decoy.get_info().name() in res.output and "(type robconf-test, 1 ch)" in res.output


def test_cli_channel_count_mismatch_is_bad_data(cli, tmp_path):
    out = _outlet("kuka", ["blast_button", "blast_point[0]", "blast_point[1]", "blast_point[2]", "operator_force"])
    res = cli("live", "--task", SPEC, "--in", "robot=kuka", "--timeout", "3", "--record", tmp_path / "r.h5")
    assert res.exit_code == 3, res.output
    assert "has 3 channel(s) but observation 'path_dev' measures the distance to a 2-D path" in res.output
    assert "5 channels: blast_button, blast_point[0]" in res.output
    assert not (tmp_path / "r.h5").exists()
    # an explicit map picks two of the three
    res = cli("live", "--task", SPEC, "--in", "robot=kuka", "--map", "robot/blast_point=1,9", "--timeout", "3")
    assert res.exit_code == 3 and "no channel '9'" in res.output
    del out


def test_cli_usage_errors(cli, tmp_path):
    assert cli("replay", tmp_path / "x.h5").exit_code == 2
    assert cli("live", "--task", SPEC, "--record", tmp_path / "nodir" / "r.h5").exit_code == 2
    assert cli("live", "--task", SPEC, "--duration", "0").exit_code == 2


# --------------------------------------------------------------------------- end to end
_ADDR = re.compile(r'(sin6?_addr|inet_addr|inet_pton)\(?[^"]*"([^"]+)"')
_CALL = re.compile(r"^\d+\s+(connect|sendto|sendmsg|bind)\((.*)$")


def network_violations(trace: str) -> list[str]:
    """strace lines that send to, connect to or join anything but 127.0.0.1 (binding the
    wildcard address to listen is allowed: it sends nothing)."""
    bad = []
    for line in trace.splitlines():
        if "MEMBERSHIP" in line or "AF_INET6" in line and re.search(r"(connect|sendto|sendmsg)\(", line):
            bad.append(line)
            continue
        m = _CALL.match(line)
        if not m or m.group(1) == "bind":
            continue
        for _, addr in _ADDR.findall(m.group(2)):
            if addr != "127.0.0.1":
                bad.append(line)
    return bad


def test_network_violations_parser():
    ok = ('12 sendto(16, "LSL:shortinfo", 85, MSG_NOSIGNAL, {sa_family=AF_INET, sin_port=htons(16571), '
          'sin_addr=inet_addr("127.0.0.1")}, 16) = 85')
    mc = ok.replace("127.0.0.1", "239.255.172.215")
    bind = '12 bind(6, {sa_family=AF_INET, sin_port=htons(16572), sin_addr=inet_addr("0.0.0.0")}, 16) = 0'
    join = '12 setsockopt(6, SOL_IP, IP_ADD_MEMBERSHIP, {imr_multiaddr=inet_addr("224.0.0.183")}, 8) = 0'
    assert network_violations("\n".join([ok, bind])) == []
    assert network_violations("\n".join([ok, mc, join])) == [mc, join]


def _robconf(*args, trace: Path | None = None, **kw) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "robconf_cli.main", *map(str, args)]
    if trace is not None:
        cmd = ["strace", "-f", "-qq", "-e", "trace=network", "-o", str(trace), *cmd]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"), **kw)


def _terminate(proc: subprocess.Popen) -> None:
    """SIGTERM to robconf itself (under strace: strace's child)."""
    import psutil

    children = psutil.Process(proc.pid).children()
    (children[0] if children else psutil.Process(proc.pid)).send_signal(signal.SIGTERM)


@pytest.mark.slow
def test_end_to_end_replay_live_record_and_rescore(tmp_path):
    from robconf.io import write_log
    from robconf.simulation import simulate

    write_log(tmp_path / "run.h5", simulate("role-change", seed=1, duration=30, operator="poor"))
    strace = shutil.which("strace") is not None
    out_name = f"robconf-{uuid.uuid4().hex[:8]}"
    live = _robconf("live", "--task", SPEC, "--out", out_name, "--record", tmp_path / "rec.h5", "--json",
                    "--scorer-delay", "5", "--inlet-timeout", "5",
                    "--timeout", "20", trace=tmp_path / "live.trace" if strace else None)
    # a test inlet on the robconf outlet
    received: list[tuple[list[float], float]] = []
    found = pylsl.resolve_byprop("name", out_name, 1, 30)
    assert found, "the live outlet did not appear"
    inlet = pylsl.StreamInlet(found[0])
    labels = []
    ch = inlet.info(timeout=5).desc().child("channels").child("channel")
    while not ch.empty():
        labels.append(ch.child_value("label"))
        ch = ch.next_sibling("channel")
    assert labels == outlet_channels(["blasting_path_accuracy", "force_sensing"]) == [
        "C", "omega", "leader", "phi[blasting_path_accuracy]", "phi[force_sensing]"]
    inlet.open_stream(timeout=5)
    stop = threading.Event()

    def read() -> None:
        while not stop.is_set():
            chunk, stamps = inlet.pull_chunk(timeout=0.2)
            received.extend(zip(chunk, stamps))

    reader = threading.Thread(target=read)
    reader.start()
    rep = _robconf("replay", tmp_path / "run.h5", "--lsl", "--speed", "10", "--wait", "20",
                   trace=tmp_path / "replay.trace" if strace else None)
    rep_out, rep_err = rep.communicate(timeout=60)
    assert rep.returncode == 0, rep_err
    assert "published robot 3000 samples at 10x" in rep_out
    n_offline = len(score(read_log(tmp_path / "run.h5"), read_spec(SPEC)).time)
    deadline = time.monotonic() + 30
    while len(received) < n_offline - 1 and time.monotonic() < deadline:  # live catches up (the last step: at the end)
        time.sleep(0.05)
    _terminate(live)
    live_out, live_err = live.communicate(timeout=60)
    time.sleep(0.5)
    stop.set()
    reader.join()
    assert live.returncode == 0, live_err
    assert "warning" not in live_err, live_err

    rec = read_log(tmp_path / "rec.h5")
    spec = read_spec(SPEC)
    import h5py

    with h5py.File(tmp_path / "rec.h5") as f:
        lv = {k: f["live"][k][()] for k in ("time", "C", "phi", "omega", "leader")}
        stored_conf = {k: f["confidence"][k][()] for k in ("time", "C", "phi")}
        assert f["live"].attrs["matches_offline"] == "true"
    orig = read_log(tmp_path / "run.h5")
    got, sent = rec.signal("robot/blast_point").values, orig.signal("robot/blast_point").values
    # what arrived before the run was stopped is recorded exactly (the last few samples may still be
    # in transit when a loaded machine delivers the stop)
    assert len(got) >= 0.95 * len(sent)
    np.testing.assert_array_equal(got, sent[:len(got)])
    buttons = rec.signal("robot/blast_button").values
    np.testing.assert_array_equal(buttons, orig.signal("robot/blast_button").values[:len(buttons)])
    # the recording re-scored offline equals the live steps bit for bit
    conf = score(rec, spec)
    rol = roles(conf, spec)
    assert len(lv["time"]) == len(conf.time) > 250
    np.testing.assert_array_equal(lv["time"], conf.time)
    np.testing.assert_array_equal(lv["C"], conf.C)
    np.testing.assert_array_equal(lv["phi"], conf.phi)
    np.testing.assert_array_equal(lv["leader"], rol.series.leader)
    np.testing.assert_allclose(lv["omega"], rol.series.omega, rtol=0, atol=1e-9)
    for key, value in stored_conf.items():
        np.testing.assert_array_equal(value, getattr(conf, key))
    # role changes: live (JSON lines) == offline roles of the recording, and there are some
    lines = [__import__("json").loads(x) for x in live_out.splitlines()]
    steps, summary = lines[:-1], lines[-1]["summary"]
    changes = [(s["t"], s["change"]) for s in steps if s["change"]]
    assert changes and changes == list(zip(rol.series.change_time.tolist(), rol.series.change_to.tolist()))
    assert summary["matches_offline"] is True and summary["steps"] == len(steps)
    # the test inlet got one sample per step, stamped t_k, with C, Ω, leader and φ
    assert [t for _, t in received] == lv["time"].tolist()
    got = np.array([row for row, _ in received])
    np.testing.assert_array_equal(got[:, 0], lv["C"])
    np.testing.assert_array_equal(got[:, 2], lv["leader"])
    np.testing.assert_array_equal(got[:, 3], lv["phi"][:, 0])
    np.testing.assert_array_equal(np.nan_to_num(got[:, 1], nan=-1e9), np.nan_to_num(lv["omega"], nan=-1e9))
    if strace:
        for name in ("live", "replay"):
            trace = (tmp_path / f"{name}.trace").read_text()
            assert re.search(r'sendto\(.*inet_addr\("127\.0\.0\.1"\)', trace), f"{name}: no LSL traffic traced"
            assert network_violations(trace) == [], f"{name} sent packets off the loopback interface"


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_docs_command_60_s_poor_operator_at_speed_10_agrees_with_offline(tmp_path):
    """docs/live.md's command: a 60 s poor-operator log (600 steps: offline takes the blocked
    scan, live steps one by one) replayed at --speed 10 into live --record. Before: "C differs
    at 287 step(s)" for a 2.8e-16 rounding difference. Now no warning, and the recording's live
    steps equal its offline score within the stated tolerance (time and leader exactly)."""
    from robconf.io import write_log
    from robconf.live.session import live_tolerance
    from robconf.simulation import simulate

    write_log(tmp_path / "run.h5", simulate("role-change", seed=3, duration=60, operator="poor"))
    out_name = f"robconf-{uuid.uuid4().hex[:8]}"
    live = _robconf("live", "--task", SPEC, "--out", out_name, "--record", tmp_path / "session.h5", "--timeout", "30")
    try:
        rep = _robconf("replay", tmp_path / "run.h5", "--lsl", "--speed", "10", "--wait", "10")
        rep_out, rep_err = rep.communicate(timeout=120)
        assert rep.returncode == 0, rep_err
        time.sleep(3.0)  # past stale_after (2 s): live steps on without its silent inlet, offline stops
        _terminate(live)
        _, live_err = live.communicate(timeout=120)
    finally:
        if live.poll() is None:
            live.kill()
    assert live.returncode == 0, live_err
    warnings = [line for line in live_err.splitlines() if line.startswith("warning")]
    assert "differ" not in live_err and all("no sample for" in w for w in warnings), live_err  # the end: silent
    spec = read_spec(SPEC)
    rec = read_log(tmp_path / "session.h5")
    conf = score(rec, spec)
    rol = roles(conf, spec)
    import h5py

    with h5py.File(tmp_path / "session.h5") as f:
        lv = {k: f["live"][k][()] for k in ("time", "C", "phi", "leader")}
        assert f["live"].attrs["matches_offline"] == "true"
    n = len(conf.time)
    assert len(lv["time"]) >= n >= 590
    tol_phi, tol_C = live_tolerance(n, len(spec.components))
    np.testing.assert_array_equal(lv["time"][:n], conf.time)
    np.testing.assert_array_equal(lv["leader"][:n], rol.series.leader)
    np.testing.assert_allclose(lv["C"][:n], conf.C, rtol=0, atol=tol_C)
    np.testing.assert_allclose(lv["phi"][:n], conf.phi, rtol=0, atol=tol_phi)


def test_compare_names_what_differs():
    from robconf.live.session import LiveResult, compare, live_tolerance

    t = np.arange(5) * 0.1
    C = np.array([1.0, 0.9, np.nan, 0.7, 0.6])

    def live(n: int, C_live: np.ndarray) -> LiveResult:
        return LiveResult(time=t[:n], C=C_live[:n], phi=C_live[:n, None], omega=np.zeros(n), leader=np.zeros(n, int),
                          latency=np.zeros(n), published=np.zeros(n), components=["a"], inlets={})

    lead = np.zeros(5, int)
    assert compare(live(5, C), t, C, C[:, None], lead) == []  # NaN == NaN here: bit for bit
    # steps taken while an inlet was silent past the earliest last sample have no offline counterpart
    assert compare(live(5, C), t[:4], C[:4], C[:4, None], lead[:4]) == []
    shorter = compare(live(4, C), t, C, C[:, None], lead)
    assert shorter == ["4 live steps, 5 offline (the live run missed steps); the first 4 steps agree"]
    off = C.copy()
    off[3] = np.nextafter(off[3], 1)  # rounding, far inside the tolerance: the same score
    assert compare(live(5, C), t, off, off[:, None], lead) == []
    off[3] = C[3] + 1e-9  # a real difference
    tol_phi, tol_C = live_tolerance(5, 1)
    assert compare(live(5, C), t, off, off[:, None], lead) == [f"C differs beyond {tol_C:.2g} at 1 step(s), first k = 3",
                                                               f"phi differs beyond {tol_phi:.2g} at 1 step(s), first k = 3"]
    off = C.copy()
    off[2] = 0.8  # NaN against a number
    assert compare(live(5, C), t, off, C[:, None], lead) == [f"C differs beyond {tol_C:.2g} at 1 step(s), first k = 2"]
    assert compare(live(5, C), t + 1e-12, C, C[:, None], lead + 1) == ["time differs at 5 step(s), first k = 0",
                                                                      "leader differs at 5 step(s), first k = 0"]


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(st.integers(512, 5000), st.floats(1e-4, 0.5), st.integers(0, 2**32 - 1))
def test_live_tolerance_bounds_the_blocked_offline_scan_against_per_step(n, tau, seed):
    """Offline advances φ in blocks, live one step at a time: never further apart than stated."""
    from robconf.live.session import live_tolerance
    from robconf.scoring.confidence import advance_phi, phi_step

    rng = np.random.default_rng(seed)
    inflow, outflow = rng.uniform(0, tau, (n, 2)), rng.uniform(0, tau, (n, 2)) * rng.uniform(0.5, 1.5)
    enabled = rng.random((n, 2)) > 0.1
    blocked = advance_phi([0.5, 1.0], inflow, outflow, enabled)
    phi = [0.5, 1.0]
    worst = 0.0
    for k in range(n):
        phi = [phi_step(p, float(i), float(o), bool(e)) for p, i, o, e in zip(phi, inflow[k], outflow[k], enabled[k])]
        worst = max(worst, float(np.max(np.abs(blocked[k] - phi))))
    assert worst <= live_tolerance(n, 2)[0]


def test_an_inlet_that_never_sends_is_reported_and_nothing_is_stepped(caplog):
    spec = read_spec(SPEC)
    out = _outlet("robot", ROBOT_CHANNELS)
    session = _session(spec, stale_after=0.2)
    assert _poll_for(session, 0.5) == []
    assert "inlet robot=robot: no sample for" in caplog.text and session.inlets[0].stale
    with pytest.raises(DataError, match="no sample received from any inlet"):
        session.recording()
    del out


# --------------------------------------------------------------------------- issue 26: bad stamps, text streams
@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
def test_non_finite_stamps_are_dropped_with_a_warning_and_the_recording_is_written(bad, caplog, tmp_path):
    """Before: one sample stamped ±inf made the re-basing NaN, live exited 3 and wrote no recording."""
    spec = read_spec(SPEC)
    name = f"robot{uuid.uuid4().hex[:6]}"  # its own stream: an outlet of another test may linger
    out = _outlet(name, ROBOT_CHANNELS)
    session = LiveSession(spec, f"robconf-{uuid.uuid4().hex[:8]}", scorer_delay=5.0, inlet_timeout=5.0).open({"robot": name}, timeout=5)
    t0 = pylsl.local_clock()
    _push(out, range(30), lambda k: t0 + 0.01 * k)
    out.push_sample(_on_path(30), bad)
    _push(out, range(31, 80), lambda k: t0 + 0.01 * k)
    _poll_for(session, 0.5)
    session.finish()
    inlet = session.inlets[0]
    times = np.array(inlet.times)
    assert len(times) == 79 and np.all(np.isfinite(times)) and np.all(np.diff(times) > 0)
    assert inlet.bad_stamps == 1 and inlet.jumps == []
    assert "not a finite time); dropped" in caplog.text
    log, differences = session.recording()
    log.save(tmp_path / "rec.h5")
    assert differences == [] and len(read_log(tmp_path / "rec.h5").signal("robot/blast_button").values) == 79
    assert session.live_result().inlets["robot"]["bad_stamps"] == 1
    session.outlet = None


def test_a_text_stream_is_refused_at_open_naming_it(cli):
    """Before: exit 1 ("could not convert string to float") once samples came."""
    name = f"robot{uuid.uuid4().hex[:6]}"
    info = pylsl.StreamInfo(name, "robconf-test", 4, 10.0, pylsl.cf_string, f"test:{name}")
    chans = info.desc().append_child("channels")
    for lab in ROBOT_CHANNELS:  # the right channels, the wrong type
        chans.append_child("channel").append_child_value("label", lab)
    out = pylsl.StreamOutlet(info)
    res = cli("live", "--task", SPEC, "--in", f"robot={name}", "--timeout", "3", "--duration", "1")
    assert res.exit_code == 3, res.output
    assert f"error: LSL stream {name!r} carries text (channel format string), not numbers (inlet robot={name}" \
        in res.output
    del out
