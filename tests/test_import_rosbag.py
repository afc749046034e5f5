"""robconf import of ROS 1 and ROS 2 bags written here with rosbags' own writers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robconf.io import open_log

T0_NS = 1_700_000_000_000_000_000  # a realistic epoch stamp
N = 50


def _messages(store):
    """WrenchStamped at 100 Hz and JointState at 50 Hz, stamps offset from receive time."""
    types = store.types
    Time = types["builtin_interfaces/msg/Time"]
    Header = types["std_msgs/msg/Header"]
    V3 = types["geometry_msgs/msg/Vector3"]
    Wrench = types["geometry_msgs/msg/Wrench"]
    WS = types["geometry_msgs/msg/WrenchStamped"]
    JS = types["sensor_msgs/msg/JointState"]
    header_fields = {f for f in Header.__dataclass_fields__ if not f.startswith("__")}

    def header(ns, frame):
        kw = {"stamp": Time(sec=ns // 10**9, nanosec=ns % 10**9), "frame_id": frame}
        if "seq" in header_fields:
            kw["seq"] = 0
        return Header(**kw)

    wrench, joints = [], []
    for k in range(N):
        stamp = T0_NS + k * 10_000_000
        msg = WS(header=header(stamp, "ft_sensor"),
                 wrench=Wrench(force=V3(x=float(k), y=-2.0 * k, z=0.5 + k), torque=V3(x=0.1 * k, y=0.0, z=-1.0)))
        wrench.append((stamp + 3_000_000, stamp, msg))  # received 3 ms after the stamp
    for k in range(N // 2):
        stamp = T0_NS + k * 20_000_000
        msg = JS(header=header(stamp, ""), name=["j1", "j2", "j3"],
                 position=np.array([k, 2.0 * k, 3.0 * k]), velocity=np.array([1.0, 1.0, 1.0]) * k,
                 effort=np.array([], dtype=np.float64))
        joints.append((stamp + 1_000_000, stamp, msg))
    return wrench, joints


def write_ros2_bag(path: Path) -> Path:
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    wrench, joints = _messages(store)
    with Writer(path, version=9) as writer:
        cw = writer.add_connection("/ft/wrench", "geometry_msgs/msg/WrenchStamped", typestore=store)
        cj = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        for conn, msgs in ((cw, wrench), (cj, joints)):
            for received, _stamp, msg in msgs:
                writer.write(conn, received, store.serialize_cdr(msg, msg.__msgtype__))
    return path


def write_ros1_bag(path: Path) -> Path:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    wrench, joints = _messages(store)
    with Writer(path) as writer:
        cw = writer.add_connection("/ft/wrench", "geometry_msgs/msg/WrenchStamped", typestore=store)
        cj = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        for conn, msgs in ((cw, wrench), (cj, joints)):
            for received, _stamp, msg in msgs:
                writer.write(conn, received, store.serialize_ros1(msg, msg.__msgtype__))
    return path


@pytest.fixture(params=["ros2", "ros1"])
def bag(request, tmp_path):
    if request.param == "ros2":
        return write_ros2_bag(tmp_path / "run_ros2")
    return write_ros1_bag(tmp_path / "run.bag")


def test_bag_topics_become_streams_with_values_and_stamps(cli, bag, tmp_path):
    out = tmp_path / "log.h5"
    result = cli("import", bag, "--topic", "/ft/wrench=ft", "--topic", "/joint_states=arm", "-o", out, "--json")
    assert result.exit_code == 0, result.output
    k = np.arange(N)
    with open_log(out) as log:
        assert sorted(log.streams) == ["arm", "ft"]
        t, fx = log.read_signal("ft/wrench.force.x")
        # header.stamp, not the receive time 3 ms later; float64 seconds since the epoch
        np.testing.assert_allclose(t, T0_NS / 1e9 + k * 0.01, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(fx, k.astype(float))
        np.testing.assert_array_equal(log.read_signal("ft/wrench.force.y")[1], -2.0 * k)
        np.testing.assert_array_equal(log.read_signal("ft/wrench.force.z")[1], 0.5 + k)
        np.testing.assert_allclose(log.read_signal("ft/wrench.torque.x")[1], 0.1 * k)
        tj, pos = log.read_signal("arm/position")
        kj = np.arange(N // 2)
        np.testing.assert_allclose(tj, T0_NS / 1e9 + kj * 0.02, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(pos, np.stack([kj, 2.0 * kj, 3.0 * kj], axis=1))
        assert log.stream_attrs("arm")["ros_name"].tolist() == ["j1", "j2", "j3"]
        assert log.stream_attrs("ft")["ros_frame_id"] == "ft_sensor"
        assert log.stream_attrs("ft")["ros_msgtype"] == "geometry_msgs/msg/WrenchStamped"
    import json

    summary = json.loads(result.stdout)
    skipped = {s["what"] for s in summary["streams"]["arm"]["skipped"]}
    assert "effort" in skipped  # an empty array is reported, not silently dropped
    assert summary["streams"]["ft"]["rate_hz"] == pytest.approx(100.0)


def test_bag_default_imports_every_topic_and_scale_unit_apply(cli, tmp_path):
    bag = write_ros2_bag(tmp_path / "b")
    out = tmp_path / "log.h5"
    result = cli("import", bag, "--scale", "wrench.force.z=-1", "--unit", "wrench.force.z=N", "-o", out)
    assert result.exit_code == 0, result.output
    with open_log(out) as log:
        assert sorted(log.streams) == ["ft_wrench", "joint_states"]
        info = log.signal_info("ft_wrench/wrench.force.z")
        assert info.unit == "N"
        np.testing.assert_array_equal(log.read_signal("ft_wrench/wrench.force.z")[1], -(0.5 + np.arange(N)))


def test_single_topic_takes_stream_name(cli, tmp_path):
    bag = write_ros1_bag(tmp_path / "b.bag")
    out = tmp_path / "log.h5"
    result = cli("import", bag, "--topic", "/ft/wrench", "--stream", "wrist", "-o", out)
    assert result.exit_code == 0, result.output
    with open_log(out) as log:
        assert log.streams == ["wrist"]


def test_receive_time_when_stamps_are_zero(tmp_path):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    from robconf.importers import ImportOptions, import_sources

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    msg_type = types["geometry_msgs/msg/WrenchStamped"]
    zero = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    V3, W = types["geometry_msgs/msg/Vector3"], types["geometry_msgs/msg/Wrench"]
    path = tmp_path / "zero"
    with Writer(path, version=9) as writer:
        conn = writer.add_connection("/w", msg_type.__msgtype__, typestore=store)
        for k in range(5):
            msg = msg_type(header=zero, wrench=W(force=V3(x=1.0 * k, y=0.0, z=0.0), torque=V3(x=0.0, y=0.0, z=0.0)))
            writer.write(conn, 5_000_000_000 + k * 1_000_000, store.serialize_cdr(msg, msg.__msgtype__))
    summary = import_sources([path], tmp_path / "o.h5", ImportOptions())
    assert any("receive time" in note for note in summary["streams"]["w"]["notes"])
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_allclose(log.stream_time("w"), 5.0 + np.arange(5) * 0.001, atol=1e-9)


def test_missing_topic_is_data_error(cli, tmp_path):
    bag = write_ros2_bag(tmp_path / "b")
    out = tmp_path / "log.h5"
    result = cli("import", bag, "--topic", "/nope", "-o", out)
    assert result.exit_code == 3
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: bag has no topic '/nope'")
    assert "/ft/wrench" in lines[0] and "Traceback" not in result.output
    assert not out.exists()


def test_damaged_bag_is_data_error(cli, tmp_path):
    bad = tmp_path / "broken.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n" + b"\x00garbage" * 10)
    before = bad.read_bytes()
    out = tmp_path / "log.h5"
    result = cli("import", bad, "-o", out)
    assert result.exit_code == 3
    assert result.stderr.startswith("error: not a readable ROS bag")
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists() and bad.read_bytes() == before


def test_stream_for_several_topics_is_usage_error(cli, tmp_path):
    bag = write_ros2_bag(tmp_path / "b")
    result = cli("import", bag, "--stream", "x", "-o", tmp_path / "o.h5")
    assert result.exit_code == 2
    assert "names one stream" in result.stderr


def test_ros2_mcap_bag(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from robconf.importers import ImportOptions, import_sources

    store = get_typestore(Stores.ROS2_HUMBLE)
    wrench, _ = _messages(store)
    path = tmp_path / "mcap_bag"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/ft/wrench", "geometry_msgs/msg/WrenchStamped", typestore=store)
        for received, _stamp, msg in wrench:
            writer.write(conn, received, store.serialize_cdr(msg, msg.__msgtype__))
    import_sources([path], tmp_path / "o.h5", ImportOptions(topics=["/ft/wrench=ft"]))
    with open_log(tmp_path / "o.h5") as log:
        np.testing.assert_array_equal(log.read_signal("ft/wrench.force.z")[1], 0.5 + np.arange(N))
