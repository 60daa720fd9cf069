"""The bag writer, reader and repair, without DDS: bags written here are read back with rosbags'
AnyReader and with mcap's own reader (and mcap_ros2's decoder), a writer cut off mid-way is read
and repaired, and metadata.yaml has what Jazzy's rosbag2 reader needs."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from hexrotor_bringup.cli.main import main
from hexrotor_bringup.recording import bag_files, types
from hexrotor_bringup.recording.bag_writer import BagWriter, mcap_file_name
from hexrotor_bringup.recording.session_metadata import (
    AIRFRAME_ATTACHMENT,
    PARAMETERS_ATTACHMENT,
    parameters_yaml,
    read_session_metadata,
)
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.rosbag2.metadata import parse_qos

NS = "/hex1"
START_NS = 1_700_000_000_000_000_000
INFINITE = QosTime(9223372036, 854775807)
OFFERED = [Qos(QosHistory.UNKNOWN, 0, QosReliability.RELIABLE, QosDurability.VOLATILE, INFINITE, INFINITE,
               QosLiveliness.AUTOMATIC, INFINITE, False)]
LATCHED = [OFFERED[0]._replace(durability=QosDurability.TRANSIENT_LOCAL)]
# topic -> (type, messages, period ns, offered QoS)
TOPICS = {
    f"{NS}/odom": ("nav_msgs/msg/Odometry", 200, 5_000_000, OFFERED),
    f"{NS}/rotor_cmd": ("hexrotor_msgs/msg/RotorCommand", 200, 5_000_000, OFFERED),
    f"{NS}/allocation/status": ("hexrotor_msgs/msg/AllocationStatus", 200, 5_000_000, OFFERED),
    f"{NS}/simulator/status": ("diagnostic_msgs/msg/DiagnosticStatus", 2, 500_000_000, OFFERED),
    f"{NS}/setpoint/pose": ("geometry_msgs/msg/PoseStamped", 1, 1, LATCHED),
}
CUSTOM = {"hexrotor.airframe": "paper_hexrotor", "hexrotor.git_revision": "0123abc", "hexrotor.namespace": NS}
PARAMETERS = {"allocator": {"method": "auto", "airframe.mass": 2.9}, "simulator": {"control_rate": 200.0}}
AIRFRAME_TEXT = "/**:\n  ros__parameters:\n    airframe:\n      mass: 2.9\n"


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _message(store, msgtype: str, k: int):
    """The k-th test message of ``msgtype``: every one different, so contents can be compared."""
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=k, nanosec=7 * k)
    header = t["std_msgs/msg/Header"](stamp=stamp, frame_id="odom")
    vec = t["geometry_msgs/msg/Vector3"]
    wrench = t["geometry_msgs/msg/Wrench"](force=vec(x=k, y=1.0, z=2.0), torque=vec(x=0.0, y=0.0, z=-k))
    point = t["geometry_msgs/msg/Point"](x=0.01 * k, y=-0.02 * k, z=2.0)
    quat = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    pose = t["geometry_msgs/msg/Pose"](position=point, orientation=quat)
    if msgtype == "nav_msgs/msg/Odometry":
        twist = t["geometry_msgs/msg/Twist"](linear=vec(x=k, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0))
        return t[msgtype](header=header, child_frame_id="base_link",
                          pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.arange(36.0)),
                          twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))
    if msgtype == "hexrotor_msgs/msg/RotorCommand":
        return t[msgtype](header=header, mode=0, values=np.full(6, 400.0 + k))
    if msgtype == "hexrotor_msgs/msg/AllocationStatus":
        return t[msgtype](header=header, demanded=wrench, achieved=wrench, saturated=np.zeros(6, dtype=bool),
                          feasible=True, failsafe=False, state="nominal", method="exact", reason="",
                          solve_time=1e-5 * k)
    if msgtype == "diagnostic_msgs/msg/DiagnosticStatus":
        kv = t["diagnostic_msgs/msg/KeyValue"](key="sim_time", value=str(k))
        return t[msgtype](level=0, name="simulator", message="running", hardware_id="sim", values=[kv])
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return t[msgtype](header=header, pose=pose)
    raise AssertionError(msgtype)


def _schedule() -> list[tuple[int, str, int]]:
    """(log time ns, topic, index) of every test message, in time order."""
    events = [(START_NS + k * period + offset, topic, k)
              for offset, (topic, (_, count, period, _)) in enumerate(TOPICS.items())
              for k in range(count)]
    return sorted(events)


def _write(bag_dir: Path, upto: int | None = None, close: bool = True, clock: FakeClock | None = None) -> BagWriter:
    """Write the test bag; ``upto`` messages only; ``close=False`` leaves the writer as a kill would."""
    store = types.typestore()
    clock = clock or FakeClock()
    writer = BagWriter(bag_dir, CUSTOM, clock=clock)
    writer.attach(AIRFRAME_ATTACHMENT, AIRFRAME_TEXT.encode())
    channels = {topic: writer.add_topic(topic, msgtype, offered)
                for topic, (msgtype, _, _, offered) in TOPICS.items()}
    writer.attach(PARAMETERS_ATTACHMENT, parameters_yaml(PARAMETERS))
    for n, (t_ns, topic, k) in enumerate(_schedule()[:upto]):
        msgtype = TOPICS[topic][0]
        writer.write(channels[topic], t_ns, store.serialize_cdr(_message(store, msgtype, k), msgtype))
        if n % 50 == 0:
            clock.now += 0.5
            writer.tick()
    if close:
        writer.close()
    return writer


def _expected_counts(upto: int | None = None) -> dict[str, int]:
    counts: dict[str, int] = {}
    for _, topic, _ in _schedule()[:upto]:
        counts[topic] = counts.get(topic, 0) + 1
    return counts


def _any_reader_messages(bag: Path) -> dict[str, list]:
    with AnyReader([bag]) as reader:
        got: dict[str, list] = {}
        for connection, timestamp, raw in reader.messages():
            got.setdefault(connection.topic, []).append((timestamp, reader.deserialize(raw, connection.msgtype)))
    return got


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bags") / "session"
    _write(path)
    return path


def test_layout_is_what_ros2_bag_record_writes(bag: Path) -> None:
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "session_0.mcap"]
    assert mcap_file_name(bag) == "session_0.mcap"
    with open(bag / "session_0.mcap", "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == "ros2"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {s.name for s in summary.schemas.values()} == {t for t, *_ in TOPICS.values()}
    for schema in summary.schemas.values():
        assert schema.data.decode() == types.message_definition(schema.name)
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    for channel in summary.channels.values():
        msgtype, _, _, offered = TOPICS[channel.topic]
        assert channel.metadata["topic_type_hash"] == types.type_hash(msgtype)
        assert parse_qos(channel.metadata["offered_qos_profiles"]) == offered
        assert "history: unknown" in channel.metadata["offered_qos_profiles"]  # v9: policy names, not numbers


def test_rosbags_anyreader_reads_every_message_back_unchanged(bag: Path) -> None:
    store = types.typestore()
    got = _any_reader_messages(bag)
    assert {topic: len(msgs) for topic, msgs in got.items()} == _expected_counts()
    expected_times = {}
    for t_ns, topic, _ in _schedule():
        expected_times.setdefault(topic, []).append(t_ns)
    for topic, (msgtype, count, _, _) in TOPICS.items():
        assert [t for t, _ in got[topic]] == expected_times[topic]
        for k, (_, msg) in enumerate(got[topic]):
            expected = _message(store, msgtype, k)
            assert store.serialize_cdr(msg, msgtype) == store.serialize_cdr(expected, msgtype)
    last_cmd = got[f"{NS}/rotor_cmd"][-1][1]
    assert last_cmd.values.tolist() == [599.0] * 6 and last_cmd.header.stamp.sec == 199


def test_mcap_reader_and_mcap_ros2_decoder_agree(bag: Path) -> None:
    decoded: dict[str, list] = {}
    with open(bag / "session_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        stats = reader.get_summary().statistics
        for _, channel, message, ros_msg in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append((message.log_time, ros_msg))
    assert {t: len(m) for t, m in decoded.items()} == _expected_counts()
    assert stats.message_count == sum(_expected_counts().values())
    odom = [m for _, m in decoded[f"{NS}/odom"]]
    assert [m.header.stamp.sec for m in odom] == list(range(200))
    assert odom[7].pose.pose.position.x == pytest.approx(0.07) and list(odom[3].pose.covariance) == list(range(36))
    status = decoded[f"{NS}/allocation/status"][-1][1]
    assert status.state == "nominal" and status.solve_time == pytest.approx(1e-5 * 199)
    assert decoded[f"{NS}/setpoint/pose"][0][1].header.frame_id == "odom"


def test_bag_info_counts_equal_the_readers(bag: Path) -> None:
    info = bag_files.bag_info(bag)
    counts = {t["name"]: t["count"] for t in info["topics"]}
    assert counts == {topic: len(msgs) for topic, msgs in _any_reader_messages(bag).items()}
    assert info["complete"] and info["has_summary"] and info["dropped_bytes"] == 0
    odom = next(t for t in info["topics"] if t["name"] == f"{NS}/odom")
    assert odom["rate_hz"] == pytest.approx(200.0) and odom["gaps"] == []
    assert info["start_ns"] == START_NS and info["ros_distro"] == "jazzy"
    assert info["custom_data"] == CUSTOM
    assert sorted(a["name"] for a in info["attachments"]) == [AIRFRAME_ATTACHMENT, PARAMETERS_ATTACHMENT]
    lone = bag_files.bag_info(bag / "session_0.mcap")  # a lone .mcap file
    assert {t["name"]: t["count"] for t in lone["topics"]} == counts


def _key_tree(value):
    if isinstance(value, dict):
        return {k: _key_tree(v) for k, v in value.items()}
    if isinstance(value, list) and value and isinstance(value[0], dict):
        return [_key_tree(value[0])]
    return type(value).__name__


def test_metadata_yaml_is_version_9_jazzy_with_rosbags_fields_and_hashes(bag: Path, tmp_path: Path) -> None:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["ros_distro"] == "jazzy" and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["session_0.mcap"] and info["files"][0]["path"] == "session_0.mcap"
    assert info["message_count"] == sum(_expected_counts().values()) == info["files"][0]["message_count"]
    assert info["custom_data"] == CUSTOM
    store = types.typestore()
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == store.hash_rihs01(meta["type"])
        assert entry["message_count"] == _expected_counts()[meta["name"]]
    # The installed rosidl type descriptions carry the same hash (what Jazzy's ros2 bag compares).
    from ament_index_python.packages import get_package_share_directory

    for msgtype in ("hexrotor_msgs/msg/RotorCommand", "nav_msgs/msg/Odometry"):
        package, _, name = msgtype.split("/")
        described = json.loads((Path(get_package_share_directory(package)) / "msg" / f"{name}.json").read_text())
        assert next(h["hash_string"] for h in described["type_hashes"] if h["type_name"] == msgtype) \
            == types.type_hash(msgtype)
    # Same fields, nested the same way, as rosbags' own rosbag2 writer (version 9, MCAP).
    reference = tmp_path / "reference"
    with RosbagsWriter(reference, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.set_custom_data("k", "v")
        connection = writer.add_connection(f"{NS}/odom", "nav_msgs/msg/Odometry", typestore=store,
                                           offered_qos_profiles=OFFERED)
        writer.write(connection, START_NS, store.serialize_cdr(_message(store, "nav_msgs/msg/Odometry", 0),
                                                               "nav_msgs/msg/Odometry"))
    theirs = yaml.safe_load((reference / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert isinstance(info.pop("custom_data"), dict) and isinstance(theirs.pop("custom_data"), dict)
    assert _key_tree(info) == _key_tree(theirs)


def test_an_existing_directory_is_refused(tmp_path: Path) -> None:
    (tmp_path / "taken").mkdir()
    with pytest.raises(FileExistsError, match="exists already"):
        BagWriter(tmp_path / "taken")


def test_a_writer_cut_off_mid_way_is_read_then_repaired(tmp_path: Path) -> None:
    live = tmp_path / "live" / "crashed"
    clock = FakeClock()
    writer = _write(live, upto=400, close=False, clock=clock)
    clock.now += 1.0
    writer.tick()  # what the recorder's loop does: the records so far reach the file, metadata.yaml too
    crashed = tmp_path / "crashed"
    shutil.copytree(live, crashed)  # the files as a kill -9 would leave them
    writer.close()
    mcap = crashed / "crashed_0.mcap"
    meta = yaml.safe_load((crashed / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["message_count"] == 400  # rewritten with the counts so far
    with open(mcap, "r+b") as f:  # and a record cut in half at the tail
        f.truncate(mcap.stat().st_size - 100)
    original = mcap.read_bytes()

    info = bag_files.bag_info(crashed)
    assert not info["complete"] and not info["has_summary"] and 0 < info["dropped_bytes"] < 2000
    assert "no summary or footer" in info["incomplete_reason"]
    assert sum(t["count"] for t in info["topics"]) == 399  # every whole message, the cut one dropped
    with pytest.raises(AnyReaderError):  # what repair is for: rosbags refuses a file without a footer
        _any_reader_messages(crashed)

    result = bag_files.repair_bag(crashed)
    assert result.repaired and result.dropped_bytes == info["dropped_bytes"]
    assert result.damaged_path == crashed / "crashed_0.mcap.damaged"
    assert result.damaged_path.read_bytes() == original  # the original kept as it was
    got = _any_reader_messages(crashed)
    expected = _expected_counts(399)
    assert {t: len(m) for t, m in got.items()} == expected
    repaired_meta = bag_files.read_metadata_file(crashed)
    assert {e["topic_metadata"]["name"]: e["message_count"] for e in repaired_meta["topics_with_message_count"]} \
        == expected
    assert repaired_meta["custom_data"] == CUSTOM and repaired_meta["relative_file_paths"] == ["crashed_0.mcap"]
    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary.chunk_indexes and summary.statistics.message_count == 399  # indexed now
    assert read_session_metadata(crashed)["parameters"] == PARAMETERS  # the attachments survived

    before = mcap.read_bytes()
    again = bag_files.repair_bag(crashed)
    assert not again.repaired and not again.metadata_rewritten
    assert mcap.read_bytes() == before and sorted(p.name for p in crashed.iterdir()) == [
        "crashed_0.mcap", "crashed_0.mcap.damaged", "metadata.yaml"]


def test_session_metadata_reads_back(bag: Path) -> None:
    session = read_session_metadata(bag)
    assert session["parameters"] == PARAMETERS
    assert session["airframe_yaml"] == AIRFRAME_TEXT
    assert session["custom_data"] == CUSTOM
    assert read_session_metadata(bag / "session_0.mcap")["custom_data"] == CUSTOM  # from the MCAP record


def test_bag_cli_info_and_repair(bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["bag", "info", str(bag)]) == 0
    text = capsys.readouterr().out
    assert f"Topic: {NS}/odom | Type: nav_msgs/msg/Odometry | Count: 200" in text
    assert "Storage id:        mcap" in text and "Status:            complete" in text
    assert main(["bag", "info", str(bag), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["message_count"] == sum(_expected_counts().values())
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    assert main(["bag", "repair", str(copy)]) == 0
    assert "nothing to repair" in capsys.readouterr().out
    assert main(["bag", "info", str(tmp_path / "missing")]) == 2
    assert "no such bag directory" in capsys.readouterr().err


def test_publisher_qos_is_stored_as_jazzy_writes_it() -> None:
    from hexrotor_bringup.recording.bag_writer import qos_profiles_yaml
    from hexrotor_bringup.recording.recorder import adapted_qos, bag_qos, known_topic_qos
    from hexrotor_control.nodes.common import RECORDED_STREAM_QOS, SETPOINT_QOS
    from rclpy.duration import Infinite
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

    offered = QoSProfile(history=HistoryPolicy.UNKNOWN, depth=0, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, deadline=Infinite, lifespan=Infinite,
                         liveliness=LivelinessPolicy.AUTOMATIC, liveliness_lease_duration=Infinite)
    assert [bag_qos(offered)] == LATCHED  # what rclpy's graph reports for a publisher, in rosbags' terms
    assert "sec: 9223372036\n    nsec: 854775807" in qos_profiles_yaml(LATCHED)
    assert adapted_qos([offered]).durability == DurabilityPolicy.TRANSIENT_LOCAL
    best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    assert adapted_qos([offered, best_effort]).reliability == ReliabilityPolicy.BEST_EFFORT
    assert adapted_qos([offered, best_effort]).durability == RECORDED_STREAM_QOS.durability
    assert known_topic_qos("setpoint/pose").durability == SETPOINT_QOS.durability
    assert known_topic_qos("odom").depth == RECORDED_STREAM_QOS.depth


def test_record_refuses_an_existing_directory_and_bad_names(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    (tmp_path / "taken").mkdir()
    assert main(["record", "-o", str(tmp_path / "taken")]) == 2
    assert "exists already; not overwriting" in capsys.readouterr().err
    assert main(["record", "-o", str(tmp_path / "new"), "bad topic"]) == 2
    assert "bad topic name 'bad topic'" in capsys.readouterr().err
    assert main(["record", "-o", str(tmp_path / "new"), "--airframe", "no_such_airframe"]) == 2
    assert "airframe 'no_such_airframe'" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()  # nothing created before the settings are checked
