"""ROS bags without ROS: ROS 1 ``.bag`` (v2.0; chunks uncompressed, bz2 or lz4) and ROS 2 bags (a rosbag2
folder: ``metadata.yaml`` beside its sqlite3 or MCAP storage), read with ``rosbags``, the well-kept pure-Python
library for them. Messages are decoded from the definitions stored in the bag itself, so custom types
(Baxter's ``baxter_core_msgs/EndpointState``) need no package.

A topic of a known layout reads as it does from MCAP: ``sensor_msgs/JointState`` by joint name (rad),
``geometry_msgs/PoseStamped`` as x y z qx qy qz qw. Any other type is read by field paths
(``source.fields = ["pose.position.x", "twist.linear.z", "position[3]"]``), one channel each, named by its
path. Time is the header stamp (``source.time = "header"``) or the time the recorder received the message
(``"receive"``). One bag holds one demo, or several when ``source.split_gap_s`` cuts it at pauses longer
than that.

``rosbags`` reads paths, not bytes: the files the runner read are written to a temporary folder first
(ROS 1: each ``.bag`` file; ROS 2: the files of one folder together).
"""

from __future__ import annotations

import dataclasses
import re
import tempfile
from pathlib import Path, PurePosixPath
from typing import Any, Sequence

import numpy as np

from contract.errors import InputError
from stages.ingest.mcap_io import POSE_CHANNELS, joint_positions
from stages.ingest.tables import RawDemo
from stages.units import UNIT_TO_SI

ROS1_MAGIC = b"#ROSBAG V2.0"
JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
_PART = re.compile(r"^([A-Za-z_]\w*)(?:\[(\d+)\])?$")


def _bags(files) -> list[tuple[str, str, list, bool]]:
    """(display, demo name, [(relative name, bytes)], is ROS 1) per bag: every ROS 1 file alone, the other
    files grouped by folder (a rosbag2 folder holds ``metadata.yaml``)."""
    out, folders = [], {}
    for f in files.files:
        if f.data[: len(ROS1_MAGIC)] == ROS1_MAGIC:
            out.append((f.display, PurePosixPath(f.name).stem, [(PurePosixPath(f.name).name, f.data)], True))
        else:
            folders.setdefault(str(PurePosixPath(f.name).parent), []).append(f)
    for folder, group in folders.items():
        names = [PurePosixPath(f.name).name for f in group]
        display = str(PurePosixPath(group[0].display).parent)
        if "metadata.yaml" not in names:
            raise InputError(f"{group[0].display}: neither a ROS 1 bag (no '#ROSBAG V2.0' header) nor part of a "
                             f"ROS 2 bag folder (no metadata.yaml beside it in {display}); source.files names "
                             f"each .bag file, or every file of each rosbag2 folder (\"bag_folder/*\")")
        out.append((display, PurePosixPath(folder).name or "bag", [(n, f.data) for n, f in zip(names, group)],
                    False))
    return out


def _field_names(obj: Any) -> list[str]:
    if not dataclasses.is_dataclass(obj):
        return []
    return [f.name for f in dataclasses.fields(obj) if not f.name.startswith("__")]


def field_value(msg: Any, path: str, where: str) -> float:
    """The number at ``path`` (``pose.position.x``, ``position[3]``) of a decoded message."""
    obj = msg
    done = []
    for part in path.split("."):
        m = _PART.match(part)
        if m is None:
            raise InputError(f"{where}: field path {path!r}: '{part}' is not a field name (or name[index])")
        name, index = m.group(1), m.group(2)
        if not hasattr(obj, name) or name not in _field_names(obj):
            at = ".".join(done) or "the message"
            raise InputError(f"{where}: field path {path!r}: no field '{name}' in {at}; its fields: "
                             f"{_field_names(obj) or type(obj).__name__}")
        obj = getattr(obj, name)
        done.append(part)
        if index is not None:
            try:
                obj = obj[int(index)]
            except (IndexError, TypeError):
                size = len(obj) if hasattr(obj, "__len__") else "no"
                raise InputError(f"{where}: field path {path!r}: {name} has {size} element(s), no [{index}]") from None
    try:
        return float(obj)
    except (TypeError, ValueError):
        raise InputError(f"{where}: field path {path!r} is a {type(obj).__name__}, not a number; its fields: "
                         f"{_field_names(obj)}") from None


class _Where:
    """'<bag>, message k on <topic>', formatted only when a message shows it."""

    __slots__ = ("display", "k", "topic")

    def __init__(self, display: str, k: int, topic: str):
        self.display, self.k, self.topic = display, k, topic

    def __str__(self) -> str:
        return f"{self.display}, message {self.k} on '{self.topic}'"


def _read_bag(path: Path, display: str, source, channels: Sequence[str]):
    """(channel names, units, values (n, C), times ns (n,), receive times ns (n,), receive times of the
    split topic's messages) of ``source.topic`` in one bag."""
    from rosbags.highlevel import AnyReader

    try:
        reader = AnyReader([path])
        reader.open()
    except Exception as e:  # rosbags' reader errors, and what a truncated file makes of its parsers
        raise InputError(f"{display}: not a readable ROS bag ({type(e).__name__}: {e})") from None
    try:
        conns = [c for c in reader.connections if c.topic == source.topic]
        markers = [c for c in reader.connections if c.topic == source.split_topic] if source.split_topic else []
        if source.split_topic and not markers:
            listing = ", ".join(sorted({c.topic for c in reader.connections}))
            raise InputError(f"{display}: no topic '{source.split_topic}' (dataset key source.split_topic) in this "
                             f"bag; its topics: {listing}")
        starts = np.array(sorted(int(t) for _, t, _ in reader.messages(connections=markers)), dtype=np.int64)
        if not conns:
            listing = ", ".join(f"{c.topic} ({c.msgtype})" for c in reader.connections) or "none"
            raise InputError(f"{display}: no topic '{source.topic}' in this bag (dataset key source.topic); its "
                             f"topics: {listing}")
        msgtype = conns[0].msgtype
        known = msgtype in (JOINT_STATE, POSE_STAMPED) and not source.fields
        if not known and not source.fields:
            raise InputError(f"{display}: topic '{source.topic}' carries {msgtype}, not a known layout "
                             f"({JOINT_STATE}, {POSE_STAMPED}): name its numbers with source.fields "
                             f"(e.g. [\"pose.position.x\"])")
        names: list[str] | None = (list(channels) or None) if (known and msgtype == JOINT_STATE) else None
        joints = known and msgtype == JOINT_STATE
        seen_names, take = None, None
        rows, stamps, received = [], [], []
        for k, (conn, t_recv, raw) in enumerate(reader.messages(connections=conns), 1):
            where = _Where(display, k, source.topic)  # the message, named only when something is wrong
            try:
                msg = reader.deserialize(raw, conn.msgtype)
            except Exception as e:
                raise InputError(f"{where}: cannot decode {conn.msgtype} ({type(e).__name__}: {e})") from None
            if joints:
                if msg.name != seen_names:  # the joint order is looked up once per change, not per message
                    names, take = joint_positions(names, msg, where)
                    seen_names, take = msg.name, np.array(take)
                if len(msg.position) != len(msg.name):
                    raise InputError(f"{where}: {len(msg.name)} names but {len(msg.position)} positions")
                rows.append(msg.position[take])
            elif known:
                p, q = msg.pose.position, msg.pose.orientation
                rows.append([p.x, p.y, p.z, q.x, q.y, q.z, q.w])
            else:
                rows.append([field_value(msg, f, where) for f in source.fields])
            h = getattr(msg, "header", None)
            st = getattr(h, "stamp", None)
            if st is None and source.time == "header":
                raise InputError(f"{where}: {conn.msgtype} has no header stamp: set source.time = \"receive\"")
            stamps.append(st.sec * 1_000_000_000 + st.nanosec if st is not None else 0)
            received.append(t_recv)
        if not rows:
            raise InputError(f"{display}: topic '{source.topic}' has no messages")
    except InputError:
        raise
    except Exception as e:  # a chunk that ends early or does not decompress
        raise InputError(f"{display}: truncated or corrupt bag ({type(e).__name__}: {e})") from None
    finally:
        reader.close()
    if known and msgtype == JOINT_STATE:
        chans, units = tuple(names), ("rad",) * len(names)
    elif known:
        chans, units = POSE_CHANNELS, ("m", "m", "m", "1", "1", "1", "1")
        if channels:
            unknown = [c for c in channels if c not in POSE_CHANNELS]
            if unknown:
                raise InputError(f"{display}: unknown channel(s) {unknown} for {POSE_STAMPED}; it has "
                                 f"{list(POSE_CHANNELS)}")
    else:
        chans, units = tuple(source.fields), tuple(source.units.get(f, "1") for f in source.fields)
    values = np.asarray(rows, dtype=np.float64)
    factors = [UNIT_TO_SI[u][1] if u in UNIT_TO_SI else 1.0 for u in units]
    units = tuple(UNIT_TO_SI[u][0] if u in UNIT_TO_SI else u for u in units)
    values = values * np.asarray(factors)
    if known and msgtype == POSE_STAMPED and channels:
        idx = [POSE_CHANNELS.index(c) for c in channels]
        values, chans, units = values[:, idx], tuple(channels), tuple(units[i] for i in idx)
    ns = np.asarray(stamps if source.time == "header" else received, dtype=np.int64)
    return chans, units, values, ns, np.asarray(received, dtype=np.int64), starts


def read_rosbags(files, source, channels: Sequence[str], space: str) -> list[RawDemo]:
    """Every demo of the bags ``source.files`` names (one per bag, or per stretch between pauses)."""
    out = []
    with tempfile.TemporaryDirectory(prefix="lfd-rosbag-") as tmp:
        for b, (display, stem, members, ros1) in enumerate(_bags(files)):
            folder = Path(tmp) / str(b)
            folder.mkdir()
            for name, data in members:
                (folder / name).write_bytes(data)
            path = folder / members[0][0] if ros1 else folder  # rosbags opens a ROS 1 file, a ROS 2 folder
            chans, units, values, ns, received, starts = _read_bag(path, display, source, channels)
            pieces = [np.arange(len(ns))]
            if source.split_gap_s is not None:
                cut = np.flatnonzero(np.diff(ns) > source.split_gap_s * 1e9) + 1
                pieces = np.split(np.arange(len(ns)), cut)
            elif source.split_topic is not None:  # a demo starts at each marker; samples before the first are cut
                which = np.searchsorted(starts, received, side="right") - 1
                pieces = [np.flatnonzero(which == m) for m in range(len(starts))]
                pieces = [p for p in pieces if len(p)]
                if not pieces:
                    raise InputError(f"{display}: no message on '{source.topic}' after the first message on "
                                     f"'{source.split_topic}'")
            for k, idx in enumerate(pieces):
                name = stem if len(pieces) == 1 else f"{stem}_{k + 1}"
                t = (ns[idx] - ns[idx[0]]).astype(np.float64) * 1e-9
                out.append(RawDemo(name=name, source=display, time=t, values=values[idx], records=idx + 1,
                                   channels=chans, units=units, kind=space, record_label="message"))
    return out
