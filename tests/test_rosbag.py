"""ROS bags: bags written here with rosbags' own writers from the real recordings in ../shared/data (Baxter
greet.dat as JointState in a ROS 1 bag, the iiwa shake demos in ROS 2 bags of both storages, a PoseStamped
path with lz4 chunks, a custom Baxter message read by field paths), read back to the same samples bit for
bit and the same times to 1 ns; and what a bad bag or a wrong key says."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shared, write_dataset
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from typer.testing import CliRunner

from contract.errors import InputError
from contract.sources import SourceFile, SourceFiles
from pipeline.cli import app
from stages.ingest.readers import read_baxter_csv, read_kuka_fri
from stages.ingest.rosbag_io import field_value, read_rosbags
from stages.schema import RosbagSource

ENDPOINT_STATE = """std_msgs/Header header
geometry_msgs/Pose pose
geometry_msgs/Twist twist
geometry_msgs/Wrench wrench
"""


def _store(ros1: bool):
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    ts.register(get_types_from_msg(ENDPOINT_STATE, "baxter_core_msgs/msg/EndpointState"))
    return ts


def _header(ts, ns: int):
    T, H = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
    stamp = T(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    ros1 = "seq" in H.__dataclass_fields__  # ROS 1 headers count messages
    return H(seq=0, stamp=stamp, frame_id="base") if ros1 else H(stamp=stamp, frame_id="base")


def joint_states(ts, ns, names, q):
    JS = ts.types["sensor_msgs/msg/JointState"]
    empty = np.array([], dtype=np.float64)
    return [JS(header=_header(ts, int(t)), name=list(names), position=np.ascontiguousarray(row, dtype=np.float64),
               velocity=empty, effort=empty) for t, row in zip(ns, q)]


def write_ros1(path, topic, msgs, ts, msgtype, compress=None, receive=None):
    w = Writer1(path)
    if compress:
        w.set_compression(compress)  # before open
    w.open()
    c = w.add_connection(topic, msgtype, typestore=ts)
    for k, m in enumerate(msgs):
        w.write(c, int(receive[k]) if receive is not None else 10**9 + k, ts.serialize_ros1(m, msgtype))
    w.close()
    return path


def write_ros2(path, topic, msgs, ts, msgtype, storage=StoragePlugin.SQLITE3):
    with Writer2(path, version=9, storage_plugin=storage) as w:
        c = w.add_connection(topic, msgtype, typestore=ts)
        for k, m in enumerate(msgs):
            w.write(c, 10**9 + k, ts.serialize_cdr(m, msgtype))
    return path


def files_of(*paths, root):
    out = []
    for p in paths:
        members = sorted(p.rglob("*")) if p.is_dir() else [p]
        out += [SourceFile(str(m.relative_to(root)), str(m), m.read_bytes()) for m in members if m.is_file()]
    return SourceFiles(tuple(out))


def src(**kw) -> RosbagSource:
    return RosbagSource(format="rosbag", files=("*",), **kw)


def _greet():
    path = shared("baxter", "birl", "greet.dat")
    return read_baxter_csv(str(path), "greet", path.read_bytes(), ())


def test_ros1_joint_state_round_trip_of_baxter_greet(tmp_path):
    raw = _greet()
    ns = np.round(raw.time * 1e9).astype(np.int64) + 1_500_000_000_000_000_000
    ts = _store(True)
    bag = write_ros1(tmp_path / "greet.bag", "/robot/joint_states", joint_states(ts, ns, raw.channels, raw.values),
                     ts, "sensor_msgs/msg/JointState")
    (d,) = read_rosbags(files_of(bag, root=tmp_path), src(topic="/robot/joint_states"), (), "joint")
    assert d.channels == raw.channels and d.name == "greet"
    np.testing.assert_array_equal(d.values, raw.values)
    np.testing.assert_array_equal(np.round(d.time * 1e9).astype(np.int64), ns - ns[0])  # to 1 ns


def test_bz2_chunks_and_a_marker_topic_that_starts_each_demo(tmp_path):
    ts = _store(True)
    raw = _greet()
    n = 300
    ns = 10**9 + np.arange(n, dtype=np.int64) * 10_000_000
    msgs = joint_states(ts, ns, raw.channels, raw.values[:n])
    Empty = ts.types["std_msgs/msg/String"]
    w = Writer1(tmp_path / "marked.bag")
    w.set_compression(Writer1.CompressionFormat.BZ2)
    w.open()
    js = w.add_connection("/joints", "sensor_msgs/msg/JointState", typestore=ts)
    mark = w.add_connection("/demo_start", "std_msgs/msg/String", typestore=ts)
    for k, m in enumerate(msgs):
        if k in (20, 150):
            w.write(mark, int(ns[k]) - 1, ts.serialize_ros1(Empty(data="go"), "std_msgs/msg/String"))
        w.write(js, int(ns[k]), ts.serialize_ros1(m, "sensor_msgs/msg/JointState"))
    w.close()
    demos = read_rosbags(files_of(tmp_path / "marked.bag", root=tmp_path),
                         src(topic="/joints", split_topic="/demo_start"), (), "joint")
    assert [d.name for d in demos] == ["marked_1", "marked_2"] and [len(d.time) for d in demos] == [130, 150]
    np.testing.assert_array_equal(demos[1].values, raw.values[150:n])
    with pytest.raises(InputError, match=r"no topic '/go' \(dataset key source\.split_topic\)"):
        read_rosbags(files_of(tmp_path / "marked.bag", root=tmp_path), src(topic="/joints", split_topic="/go"), (),
                     "joint")


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_ros2_bags_of_the_iiwa_shake_demos(tmp_path, storage):
    ts = _store(False)
    bags, raws = [], []
    for k, name in enumerate(("shake_demo1.txt", "shake_demo2.txt")):
        path = shared("kuka_iiwa14", "handguiding", name)
        raw = read_kuka_fri(str(path), name, path.read_bytes(), ())
        ns = np.round(raw.time * 1e9).astype(np.int64)
        bags.append(write_ros2(tmp_path / f"demo{k + 1}", "/iiwa/joint_states",
                               joint_states(ts, ns, raw.channels, raw.values), ts, "sensor_msgs/msg/JointState",
                               storage))
        raws.append(raw)
    demos = read_rosbags(files_of(*bags, root=tmp_path), src(topic="/iiwa/joint_states"), ("lbr_iiwa_joint_4",),
                         "joint")
    assert [d.name for d in demos] == ["demo1", "demo2"]
    for d, raw in zip(demos, raws):
        np.testing.assert_array_equal(d.values[:, 0], raw.values[:, 3])
        np.testing.assert_allclose(d.time, raw.time - raw.time[0], atol=1e-9)


def test_pose_stamped_with_lz4_chunks_and_receive_time(tmp_path):
    ts = _store(True)
    PS, P = ts.types["geometry_msgs/msg/PoseStamped"], ts.types["geometry_msgs/msg/Pose"]
    Pt, Q = ts.types["geometry_msgs/msg/Point"], ts.types["geometry_msgs/msg/Quaternion"]
    xyz = np.c_[np.linspace(0, 0.3, 200), np.sin(np.linspace(0, 3, 200)) * 0.1, np.full(200, 0.2)]
    msgs = [PS(header=_header(ts, 0), pose=P(position=Pt(x=a, y=b, z=c), orientation=Q(x=0, y=0, z=0, w=1)))
            for a, b, c in xyz]
    receive = 2 * 10**9 + np.arange(200) * 10_000_000
    bag = write_ros1(tmp_path / "path.bag", "/pen", msgs, ts, "geometry_msgs/msg/PoseStamped",
                     compress=Writer1.CompressionFormat.LZ4, receive=receive)
    (d,) = read_rosbags(files_of(bag, root=tmp_path), src(topic="/pen", time="receive"), ("x", "y"), "cartesian")
    np.testing.assert_array_equal(d.values, xyz[:, :2])
    np.testing.assert_allclose(d.time, np.arange(200) * 0.01, atol=1e-9)
    assert d.units == ("m", "m")


def _endpoint_bag(tmp_path, n=120):
    ts = _store(True)
    ES = ts.types["baxter_core_msgs/msg/EndpointState"]
    P, Pt, Q, Tw, V, Wr = (ts.types[f"geometry_msgs/msg/{n}"]
                           for n in ("Pose", "Point", "Quaternion", "Twist", "Vector3", "Wrench"))
    t = np.arange(n) * 0.01
    t[60:] += 2.0  # a pause: two demos
    msgs = [ES(header=_header(ts, int(round(s * 1e9))),
               pose=P(position=Pt(x=s, y=0.0, z=1.0), orientation=Q(x=0, y=0, z=0, w=1)),
               twist=Tw(linear=V(x=0, y=0, z=-s), angular=V(x=0, y=0, z=0)),
               wrench=Wr(force=V(x=0, y=0, z=0), torque=V(x=0, y=0, z=0))) for s in t]
    return write_ros1(tmp_path / "endpoint.bag", "/robot/limb/left/endpoint_state", msgs, ts,
                      "baxter_core_msgs/msg/EndpointState"), t


def test_a_custom_type_by_field_paths_split_at_a_pause(tmp_path):
    """Baxter's EndpointState is in no typestore: the bag's own definition decodes it."""
    bag, t = _endpoint_bag(tmp_path)
    demos = read_rosbags(files_of(bag, root=tmp_path),
                         src(topic="/robot/limb/left/endpoint_state", fields=("pose.position.x", "twist.linear.z"),
                             units={"pose.position.x": "mm"}, split_gap_s=1.0), (), "cartesian")
    assert [d.name for d in demos] == ["endpoint_1", "endpoint_2"] and [len(d.time) for d in demos] == [60, 60]
    np.testing.assert_allclose(demos[1].values[:, 0], t[60:] * 1e-3)
    np.testing.assert_array_equal(demos[1].values[:, 1], -t[60:])
    assert demos[0].channels == ("pose.position.x", "twist.linear.z") and demos[0].units == ("m", "1")


def test_field_paths_index_arrays():
    ts = _store(True)
    (m,) = joint_states(ts, [0], ["a", "b", "c", "d"], [[0.0, 1.0, 2.0, 3.5]])
    assert field_value(m, "position[3]", "x") == 3.5
    with pytest.raises(InputError, match=r"position has 4 element\(s\), no \[7\]"):
        field_value(m, "position[7]", "x")
    with pytest.raises(InputError, match=r"no field 'stamp' in the message; its fields: \['header', 'name'"):
        field_value(m, "stamp.sec", "x")
    with pytest.raises(InputError, match=r"no field 'secs' in header\.stamp; its fields: \['sec', 'nanosec'\]"):
        field_value(m, "header.stamp.secs", "x")


def test_bad_bags_and_keys(tmp_path):
    bag, _ = _endpoint_bag(tmp_path)
    files = files_of(bag, root=tmp_path)
    with pytest.raises(InputError, match=r"endpoint\.bag: no topic '/nope' in this bag .*its topics: "
                                         r"/robot/limb/left/endpoint_state \(baxter_core_msgs/msg/EndpointState\)"):
        read_rosbags(files, src(topic="/nope"), (), "cartesian")
    with pytest.raises(InputError, match=r"carries baxter_core_msgs/msg/EndpointState, not a known layout"):
        read_rosbags(files, src(topic="/robot/limb/left/endpoint_state"), (), "cartesian")
    with pytest.raises(InputError, match=r"message 1 on '/robot/limb/left/endpoint_state': field path "
                                         r"'pose.orientation.v': no field 'v' in pose\.orientation"):
        read_rosbags(files, src(topic="/robot/limb/left/endpoint_state", fields=("pose.orientation.v",)), (),
                     "cartesian")
    data = bag.read_bytes()
    cut = SourceFiles((SourceFile("endpoint.bag", "endpoint.bag", data[: len(data) // 2]),))
    with pytest.raises(InputError, match=r"endpoint\.bag: (not a readable ROS bag|truncated or corrupt bag)"):
        read_rosbags(cut, src(topic="/robot/limb/left/endpoint_state", fields=("pose.position.x",)), (), "cartesian")
    stray = SourceFiles((SourceFile("d/notes.txt", "d/notes.txt", b"hello"),))
    with pytest.raises(InputError, match=r"d/notes\.txt: neither a ROS 1 bag .* nor part of a ROS 2 bag folder"):
        read_rosbags(stray, src(topic="/x"), (), "cartesian")


def test_lfd_run_reads_a_ros1_bag(tmp_path):
    raw = _greet()
    ns = np.round(raw.time * 1e9).astype(np.int64)
    ts = _store(True)
    folder = write_dataset(tmp_path / "d", 'robot = "baxter"\nspace = "joint"\nchannels = ["left_s0", "left_s1", '
                           '"left_e0", "left_e1", "left_w0", "left_w1", "left_w2"]\n[source]\nformat = "rosbag"\n'
                           'files = ["*.bag"]\ntopic = "/robot/joint_states"\n[params.gmm_gmr]\nn_components = 8\n')
    write_ros1(folder / "greet.bag", "/robot/joint_states", joint_states(ts, ns, raw.channels, raw.values), ts,
               "sensor_msgs/msg/JointState")
    r = CliRunner().invoke(app, ["run", str(folder), "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.stderr
    assert (tmp_path / "o" / "d" / "dmp" / "manifest.json").is_file()


def test_lfd_run_reads_a_ros2_bag_folder(tmp_path):
    path = shared("kuka_iiwa14", "handguiding", "shake_demo1.txt")
    raw = read_kuka_fri(str(path), "shake", path.read_bytes(), ())
    ts = _store(False)
    folder = write_dataset(tmp_path / "d", 'robot = "kuka_iiwa"\nspace = "joint"\n[source]\nformat = "rosbag"\n'
                           'files = ["shake_bag/*"]\ntopic = "/iiwa/joint_states"\n')
    ns = np.round(raw.time * 1e9).astype(np.int64)
    write_ros2(folder / "shake_bag", "/iiwa/joint_states", joint_states(ts, ns, raw.channels, raw.values), ts,
               "sensor_msgs/msg/JointState")
    r = CliRunner().invoke(app, ["run", str(folder), "--out", str(tmp_path / "o"), "--only", "ingest"])
    assert r.exit_code == 0, r.stderr
    import json

    m = json.loads((tmp_path / "o" / "d" / "ingest" / "manifest.json").read_text())["metrics"]
    assert m["summary"]["demos"] == 1 and m["demos"][0]["name"] == "shake_bag"
