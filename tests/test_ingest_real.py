"""Ingest of every source format on the real recordings in ../shared/data (and files the tests write in
the formats that have no public sample here: NTU .skeleton, MCAP JointState / PoseStamped)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from conftest import ROOT, TEST_DATASETS, shared, write_dataset

from pipeline.runner import Runner
from stages.graph import PIPELINE
from stages.ingest import mcap_io
from stages.types import KINECT_JOINTS, Demonstrations


def ingest(folder, out) -> Demonstrations:
    r = Runner(PIPELINE, folder, out)
    r.run(only="ingest")
    return r.refs["demos"].get()


def check_normalised(demos: Demonstrations):
    for d in demos.demos:
        assert d.time[0] == 0.0
        assert np.all(np.diff(d.time) > 0), d.name
        assert d.values.shape == (d.n_samples, len(demos.channels))
        assert np.isfinite(d.values).all()
        assert d.stats["samples"] == d.n_samples


def test_lasa_sine_in_metres(tmp_path):
    demos = ingest(ROOT / "datasets" / "lasa_sine", tmp_path)
    check_normalised(demos)
    assert demos.kind == "cartesian" and demos.channels == ("x", "y") and demos.units == ("m", "m")
    assert len(demos.demos) == 7 and all(d.n_samples == 1000 for d in demos.demos)
    for d in demos.demos:
        # LASA drawings end at the origin and span a few centimetres (mm -> m).
        np.testing.assert_allclose(d.values[-1], 0.0, atol=1e-3)
        assert 0.005 < np.ptp(d.values, axis=0).max() < 0.06


def test_kinect_v2_captures(tmp_path):
    shared("kinect_v2", "microsoft_labanotation")
    demos = ingest(TEST_DATASETS / "kinect_labanotation", tmp_path)
    check_normalised(demos)
    assert demos.kind == "skeleton" and demos.joints == KINECT_JOINTS and len(demos.channels) == 75
    assert [d.name for d in demos.demos] == ["Ges01_wavehand", "Ges02_balancinghands", "Ges03_drawlines",
                                             "Ges04_comehere", "Ges05_demopoint"]
    assert [d.n_samples for d in demos.demos] == [154, 161, 213, 172, 190]
    for d in demos.demos:
        assert 29.5 < d.stats["rate_hz"] < 31.0
        assert d.tracking.shape == (d.n_samples, 25) and set(np.unique(d.tracking)) <= {0, 1, 2}
        pos = demos.positions(d)
        # Camera space: the person stands 1.5-4 m in front of the sensor.
        assert 1.5 < np.median(pos[:, :, 2]) < 4.0
    assert sum(d.stats["dropped_frames"] for d in demos.demos) > 0  # the captures drop frames (gaps ~67 ms)
    assert sum(d.stats["tracking"]["inferred"] for d in demos.demos) > 0


def test_baxter_greet_duplicates_and_grippers(tmp_path):
    shared("baxter", "birl", "greet.dat")
    demos = ingest(TEST_DATASETS / "baxter_greet", tmp_path)
    check_normalised(demos)
    (d,) = demos.demos
    assert d.stats["duplicates_removed"] >= 1
    assert d.n_samples == 2322 - d.stats["duplicates_removed"]
    assert demos.channels[-1] == "left_gripper" and demos.units[-1] == "1"
    assert 0.0 <= d.values[:, -1].min() and d.values[:, -1].max() <= 1.0
    # Joint angles are untouched: they still sit on Baxter's 14-bit encoder grid.
    ticks = d.values[:, :7] / (2 * np.pi / 16384)
    np.testing.assert_allclose(ticks, np.round(ticks), atol=1e-4)
    assert 99.0 < d.stats["rate_hz"] < 101.0


def test_baxter_explore_without_grippers_trimmed(tmp_path):
    shared("baxter", "learn_kinematics", "Explore1JA.csv")
    demos = ingest(TEST_DATASETS / "baxter_explore", tmp_path)
    check_normalised(demos)
    assert len(demos.channels) == 14 and not any("gripper" in c for c in demos.channels)
    (d,) = demos.demos
    assert d.stats["trimmed_start"] > 0
    assert d.n_samples == 5635 - d.stats["trimmed_start"] - d.stats["trimmed_end"]


def test_kuka_iiwa_handguiding(tmp_path):
    shared("kuka_iiwa14", "handguiding")
    demos = ingest(TEST_DATASETS / "kuka_shake", tmp_path)
    check_normalised(demos)
    assert demos.channels == tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))
    assert [d.name for d in demos.demos] == ["shake", "shake_demo1", "shake_demo2"]
    for d in demos.demos:
        assert abs(d.stats["rate_hz"] - 1000 / 3) < 0.5
        assert np.abs(d.values).max() < 3.1  # rad, within the iiwa's joint ranges


def test_plain_csv_endpoint_pose(tmp_path):
    src = shared("baxter", "learn_kinematics", "Explore1EE.csv")
    folder = write_dataset(tmp_path / "ee", f"""
robot = "baxter"
space = "cartesian"
channels = ["poselinear_left_x", "poselinear_left_y", "poselinear_left_z"]
[source]
format = "csv"
files = ["{src}"]
allow_outside = true
units = {{ poselinear_left_x = "m", poselinear_left_y = "m", poselinear_left_z = "m" }}
""")
    demos = ingest(folder, tmp_path / "out")
    check_normalised(demos)
    assert demos.units == ("m", "m", "m") and demos.kind == "cartesian"
    assert np.linalg.norm(demos.demos[0].values, axis=1).max() < 1.5  # Baxter's reach


def test_plain_csv_converts_units_to_si(tmp_path):
    folder = write_dataset(tmp_path / "u", """
robot = "kuka_iiwa"
space = "cartesian"
[source]
format = "csv"
files = ["d.csv"]
time_column = "t_ms"
time_unit = "ms"
units = { x = "mm", a = "deg" }
""", {"d.csv": "t_ms,x,a\n0,10,90\n10,20,180\n20,30,270\n"})
    demos = ingest(folder, tmp_path / "out")
    d = demos.demos[0]
    np.testing.assert_allclose(d.time, [0, 0.01, 0.02])
    np.testing.assert_allclose(d.values[:, 0], [0.01, 0.02, 0.03])
    np.testing.assert_allclose(d.values[:, 1], np.deg2rad([90, 180, 270]))
    assert demos.units == ("m", "rad")


def ntu_text(frames: list[list[tuple[str, np.ndarray, np.ndarray]]]) -> str:
    """Write frames (each a list of (bodyID, xyz (25, 3), states (25,))) in NTU RGB+D .skeleton text."""
    out = [str(len(frames))]
    for bodies in frames:
        out.append(str(len(bodies)))
        for body_id, xyz, st in bodies:
            out.append(f"{body_id} 0 1 1 1 1 0 0.1 0.2 2")
            out.append("25")
            for p, s in zip(xyz, st):
                out.append(" ".join(f"{v:.7g}" for v in (*p, 250.1, 200.2, 900.3, 500.4, 0.5, 0.1, 0.2, 0.3))
                           + f" {int(s)}")
    return "\n".join(out) + "\n"


def test_ntu_skeleton_written_by_the_test(tmp_path):
    """Real Kinect joint positions written in NTU layout, with a second person and frames where the
    first person is missing, read back."""
    shared("kinect_v2", "microsoft_labanotation")
    kin = ingest(TEST_DATASETS / "kinect_labanotation", tmp_path / "k")
    d = kin.demos[0]
    pos, st = kin.positions(d)[:40], d.tracking[:40]
    frames = []
    for f in range(40):
        bodies = [] if f in (10, 11, 25) else [("72057594037931101", pos[f], st[f])]
        if f % 3 == 0:
            bodies.append(("72057594037931999", pos[f] + 1.0, st[f]))
        frames.append(bodies)
    folder = write_dataset(tmp_path / "ntu", """
robot = "baxter"
space = "joint"
[source]
format = "ntu_skeleton"
files = ["*.skeleton"]
""", {"S001C001P001R001A001.skeleton": ntu_text(frames)})
    demos = ingest(folder, tmp_path / "out")
    (n,) = demos.demos
    keep = [f for f in range(40) if f not in (10, 11, 25)]
    np.testing.assert_allclose(demos.positions(n), pos[keep], atol=1e-6)
    np.testing.assert_array_equal(n.tracking, st[keep])
    np.testing.assert_allclose(n.time, np.array(keep, float) / 30 - keep[0] / 30)
    assert n.stats["frames_without_body"] == 3 and n.stats["dropped_frames"] == 3


@pytest.mark.parametrize("which", ["baxter", "iiwa"])
def test_mcap_jointstate_round_trip_of_real_recordings(tmp_path, which):
    """An MCAP (zstd chunks) written from a real recording gives back the same samples."""
    if which == "baxter":
        shared("baxter", "birl", "greet.dat")
        src = ingest(TEST_DATASETS / "baxter_greet", tmp_path / "src")
    else:
        shared("kuka_iiwa14", "handguiding")
        src = ingest(TEST_DATASETS / "kuka_shake", tmp_path / "src")
    d = src.demos[0]
    names = [c for c in src.channels if not c.endswith("gripper")]
    cols = [src.channels.index(c) for c in names]
    buf = io.BytesIO()
    # Names in reverse order in the messages: ingest must select by name, not position.
    mcap_io.write_mcap(buf, "/robot/joint_states", mcap_io.JOINT_STATE, d.time, d.values[:, cols][:, ::-1],
                       names=names[::-1])
    folder = write_dataset(tmp_path / "m", f"""
robot = "{'baxter' if which == 'baxter' else 'kuka_iiwa'}"
space = "joint"
channels = {names!r}
[source]
format = "mcap"
files = ["demo.mcap"]
topic = "/robot/joint_states"
""".replace("'", '"'), {"demo.mcap": buf.getvalue()})
    back = ingest(folder, tmp_path / "out")
    (b,) = back.demos
    assert back.channels == tuple(names)
    np.testing.assert_allclose(b.time, d.time, atol=1e-9)  # ns stamps
    np.testing.assert_array_equal(b.values, d.values[:, cols])


def test_mcap_pose_stamped(tmp_path):
    src = shared("baxter", "learn_kinematics", "Explore1EE.csv")
    import pandas as pd

    ee = pd.read_csv(src).iloc[:500]
    cols = ["poselinear_left_x", "poselinear_left_y", "poselinear_left_z", "poseangle_left_x",
            "poseangle_left_y", "poseangle_left_z", "poseangle_left_w"]
    buf = io.BytesIO()
    mcap_io.write_mcap(buf, "/ee", mcap_io.POSE_STAMPED, ee["time"].to_numpy() - ee["time"].iloc[0],
                       ee[cols].to_numpy())
    folder = write_dataset(tmp_path / "p", """
robot = "baxter"
space = "cartesian"
[source]
format = "mcap"
files = ["ee.mcap"]
topic = "/ee"
""", {"ee.mcap": buf.getvalue()})
    demos = ingest(folder, tmp_path / "out")
    assert demos.channels == mcap_io.POSE_CHANNELS and demos.kind == "cartesian"
    np.testing.assert_array_equal(demos.demos[0].values, ee[cols].to_numpy())


def test_a_joint_path_from_kinect_skeletons(tmp_path):
    """channels = ["HandRight.x", ...] turns skeletons into the hand's Cartesian path, tracking kept."""
    shared("kinect_v2", "microsoft_labanotation")
    full = ingest(TEST_DATASETS / "kinect_labanotation", tmp_path / "full")
    hand = ingest(TEST_DATASETS / "kinect_hand_path", tmp_path / "hand")
    check_normalised(hand)
    assert hand.kind == "cartesian" and hand.channels == ("HandRight.x", "HandRight.y", "HandRight.z")
    assert hand.joints == ("HandRight",) and hand.units == ("m",) * 3
    src = {d.name: d for d in full.demos}
    j = KINECT_JOINTS.index("HandRight")
    for d in hand.demos:
        np.testing.assert_array_equal(d.values, full.positions(src[d.name])[:, j])
        np.testing.assert_array_equal(d.tracking[:, 0], src[d.name].tracking[:, j])


def test_kinect_csv_writer_round_trips_real_captures(tmp_path):
    from stages.ingest.readers import read_kinect_csv, write_kinect_csv

    src = shared("kinect_v2", "microsoft_labanotation", "Ges01_wavehand.csv")
    a = read_kinect_csv(str(src), "a", src.read_bytes())
    ticks0 = int(src.read_text().split(",", 1)[0])
    data = write_kinect_csv(a.time, a.values.reshape(-1, 25, 3), a.tracking, start_ticks=ticks0)
    b = read_kinect_csv("b.csv", "b", data)
    np.testing.assert_allclose(b.time, a.time, atol=1e-7)
    np.testing.assert_array_equal(b.values, a.values)
    np.testing.assert_array_equal(b.tracking, a.tracking)
    assert data.splitlines()[0].split(b",")[0] == src.read_bytes().splitlines()[0].split(b",")[0]
