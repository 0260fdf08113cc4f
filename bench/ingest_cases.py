"""Reading speed of the binary formats against their libraries iterating the same file bare: a ROS 1 bag of
100k JointState messages (rosbags' AnyReader, deserialising every message) and a 1000 x 6 MAT file
(``scipy.io.loadmat``)."""

from __future__ import annotations

import io
import tempfile
from pathlib import Path

import numpy as np

from bench.harness import Run, case


def _joint_state_bag(path: Path, n: int) -> None:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    JS, H, T = (ts.types[k] for k in ("sensor_msgs/msg/JointState", "std_msgs/msg/Header",
                                      "builtin_interfaces/msg/Time"))
    names = [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]
    q = np.sin(np.linspace(0, 20, n))[:, None] * np.linspace(0.5, 1.5, 7)[None]
    empty = np.array([], dtype=np.float64)
    with Writer(path) as w:
        c = w.add_connection("/joint_states", JS.__msgtype__, typestore=ts)
        for k in range(n):
            ns = 10**9 + k * 3_000_000
            m = JS(header=H(seq=k, stamp=T(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""), name=names,
                   position=np.ascontiguousarray(q[k]), velocity=empty, effort=empty)
            w.write(c, ns, ts.serialize_ros1(m, JS.__msgtype__))


@case("ingest")
def binary_format_cases(opts):
    from contract.sources import SourceFile, SourceFiles
    from stages.ingest.mat_io import read_mat
    from stages.ingest.rosbag_io import read_rosbags
    from stages.schema import MatSource, RosbagSource

    n = 10_000 if opts.quick else 100_000
    tmp = Path(tempfile.mkdtemp(prefix="lfd-bench-"))
    bag = tmp / "js.bag"
    _joint_state_bag(bag, n)
    files = SourceFiles((SourceFile("js.bag", str(bag), bag.read_bytes()),))
    source = RosbagSource(format="rosbag", files=("js.bag",), topic="/joint_states")

    def bare():
        from rosbags.highlevel import AnyReader

        with AnyReader([bag]) as r:
            return sum(1 for c, t, raw in r.messages(connections=r.connections) if r.deserialize(raw, c.msgtype))

    extra = {"messages": n, "file_MiB": round(bag.stat().st_size / 2**20, 1)}
    yield Run("rosbag1_read_joint_states", "ours (read_rosbags: demo arrays)",
              lambda: read_rosbags(files, source, (), "joint"), n=n, d=7, repeat=3, memory=False, extra=extra)
    yield Run("rosbag1_read_joint_states", "rosbags AnyReader (iterate + deserialize)", bare, n=n, d=7, repeat=3,
              memory=False, extra=extra)

    import scipy.io as sio

    buf = io.BytesIO()
    cell = np.empty((1, 1), dtype=object)
    cell[0, 0] = np.random.default_rng(0).normal(size=(1000, 6))
    sio.savemat(buf, {"demos": cell})
    data = buf.getvalue()
    mat = MatSource(format="mat", files=("a.mat",), demos="demos{}", rate_hz=100.0, layout="samples_x_channels")
    yield Run("mat_read_1000x6", "ours (read_mat)", lambda: read_mat("a.mat", "a", data, mat, (), "joint"),
              n=1000, d=6)
    yield Run("mat_read_1000x6", "scipy.io.loadmat", lambda: sio.loadmat(io.BytesIO(data), simplify_cells=True),
              n=1000, d=6)
