"""MCAP (ROS 2 profile, CDR) without ROS: ``sensor_msgs/msg/JointState`` and
``geometry_msgs/msg/PoseStamped`` read into demos, and written (for exports and tests).

Reading streams every record in order (``NonSeekingReader`` with CRC checks), so a truncated or
corrupt file is an error naming the message where it broke, never a silently shorter demo.
"""

from __future__ import annotations

import io
import struct
from typing import Sequence

import numpy as np

from contract.errors import InputError
from stages.ingest.tables import RawDemo

JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_CHANNELS = ("x", "y", "z", "qx", "qy", "qz", "qw")

def joint_positions(names: list[str] | None, msg, where) -> tuple[list[str], list[int]]:
    """(the joints to keep, their indices in this JointState ``msg``): ``names`` or, if None, the message's
    own; an unknown name, or names and positions of different lengths, is an error at ``where``."""
    if names is None:
        names = list(msg.name)
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        raise InputError(f"{where}: unknown joint name(s) {missing}; the message has {list(msg.name)}")
    if len(msg.position) != len(msg.name):
        raise InputError(f"{where}: {len(msg.name)} names but {len(msg.position)} positions")
    return names, [index[n] for n in names]


_TIME = """================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec"""
_HEADER = """================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
""" + _TIME

MSGDEFS = {
    JOINT_STATE: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
                 "float64[] effort\n" + _HEADER,
    POSE_STAMPED: "std_msgs/Header header\ngeometry_msgs/Pose pose\n"
                  "================================================================================\n"
                  "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"
                  "================================================================================\n"
                  "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
                  "================================================================================\n"
                  "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
                  + _HEADER,
}


def read_mcap(display: str, name: str, data: bytes, topic: str, channels: Sequence[str]) -> RawDemo:
    """One demo from ``topic`` of an MCAP file.

    JointState: one channel per joint name (``channels``, or every name of the first message), rad.
    PoseStamped: x, y, z (m) and the quaternion qx, qy, qz, qw. Time is the header stamp (the log
    time where stamps are all zero), seconds.
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    from mcap_ros2.decoder import DecoderFactory

    if not data:
        raise InputError(f"{display}: the file is empty")
    factory = DecoderFactory()
    topics: dict[str, str] = {}
    stamps, logs, rows, records = [], [], [], []
    decoder = None
    schema_name = None
    names: list[str] | None = list(channels) or None
    count = 0
    try:
        reader = NonSeekingReader(io.BytesIO(data), validate_crcs=True)
        for schema, channel, message in reader.iter_messages():
            count += 1
            topics.setdefault(channel.topic, schema.name if schema else "(no schema)")
            if channel.topic != topic:
                continue
            if schema is None or schema.name not in (JOINT_STATE, POSE_STAMPED):
                raise InputError(f"{display}: topic '{topic}' carries {schema.name if schema else 'no schema'}; "
                                 f"expected {JOINT_STATE} or {POSE_STAMPED}")
            if decoder is None:
                schema_name = schema.name
                decoder = factory.decoder_for(channel.message_encoding, schema)
                if decoder is None:
                    raise InputError(f"{display}: topic '{topic}' has message encoding "
                                     f"'{channel.message_encoding}'; expected cdr")
            msg = decoder(message.data)
            k = len(rows)
            if schema_name == JOINT_STATE:
                names, take = joint_positions(names, msg, f"{display}, message {k + 1} on '{topic}'")
                rows.append([msg.position[i] for i in take])
            else:
                p, q = msg.pose.position, msg.pose.orientation
                rows.append([p.x, p.y, p.z, q.x, q.y, q.z, q.w])
            stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            logs.append(message.log_time)
            records.append(k + 1)
    except InputError:
        raise
    except (McapError, EOFError, ValueError, KeyError, IndexError, struct.error, OverflowError, MemoryError) as e:
        raise InputError(f"{display}: truncated or corrupt MCAP after {count} record(s) read: "
                         f"{type(e).__name__}: {e}") from None
    except (AttributeError, TypeError) as e:  # a message that does not decode to what its schema names
        raise InputError(f"{display}: message {count} on '{topic}' does not match its schema {schema_name}: "
                         f"{e}") from None
    except Exception as e:  # zstd / lz4 decompression errors have library-specific types
        if type(e).__module__.split(".")[0] in ("zstandard", "lz4", "_zstd"):
            raise InputError(f"{display}: corrupt compressed chunk after {count} record(s): {e}") from None
        raise
    if not rows:
        if topic in topics:
            raise InputError(f"{display}: topic '{topic}' has no messages")
        listing = ", ".join(f"{t} ({s})" for t, s in sorted(topics.items())) or "none"
        raise InputError(f"{display}: no topic '{topic}' in this MCAP; its topics: {listing}")
    ns = np.asarray(stamps if any(stamps) else logs, dtype=np.int64)
    time = (ns - ns[0]).astype(np.float64) * 1e-9
    values = np.asarray(rows, dtype=np.float64)
    bad = ~np.isfinite(values)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InputError(f"{display}, message {records[i]} on '{topic}': non-finite value in channel {j + 1}")
    if schema_name == JOINT_STATE:
        chans, units, kind = tuple(names), ("rad",) * len(names), "joint"
    else:
        chans, units, kind = POSE_CHANNELS, ("m", "m", "m", "1", "1", "1", "1"), "cartesian"
        if channels:
            unknown = [c for c in channels if c not in POSE_CHANNELS]
            if unknown:
                raise InputError(f"{display}: unknown channel(s) {unknown} for {POSE_STAMPED}; "
                                 f"it has {list(POSE_CHANNELS)}")
            idx = [POSE_CHANNELS.index(c) for c in channels]
            values, chans, units = values[:, idx], tuple(channels), tuple(units[i] for i in idx)
    return RawDemo(name=name, source=display, time=time, values=values, records=np.asarray(records),
                   channels=chans, units=units, kind=kind, record_label="message")


def write_mcap(stream, topic: str, schema_name: str, time_s: np.ndarray, values: np.ndarray,
               names: Sequence[str] = (), start_ns: int = 1_700_000_000_000_000_000, frame_id: str = "base",
               compression: str = "zstd") -> None:
    """Write a demo as ROS 2 messages on ``topic`` (JointState with ``names``, or PoseStamped from
    x y z qx qy qz qw columns), stamped ``start_ns + time``."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    w = Writer(stream, compression=CompressionType[compression.upper()])
    schema = w.register_msgdef(schema_name, MSGDEFS[schema_name])
    for t, row in zip(np.asarray(time_s), np.asarray(values)):
        ns = start_ns + int(round(float(t) * 1e9))
        header = {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}, "frame_id": frame_id}
        if schema_name == JOINT_STATE:
            msg = {"header": header, "name": list(names), "position": [float(x) for x in row],
                   "velocity": [], "effort": []}
        else:
            msg = {"header": header, "pose": {"position": dict(zip("xyz", map(float, row[:3]))),
                                              "orientation": dict(zip("xyzw", map(float, row[3:7])))}}
        w.write_message(topic, schema, msg, log_time=ns, publish_time=ns)
    w.finish()
