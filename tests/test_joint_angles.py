"""joint_angles: the angle formulas invert their forward model, the body frame makes them independent of
the sensor, degeneracies and tracking glitches never become NaN or pi jumps, the Baxter mapping is checked
by PyBullet, and real Kinect captures come through with bounded frame-to-frame steps."""

from __future__ import annotations

import filecmp
import importlib.util
import json

import numpy as np
import pytest
from conftest import ROOT, TEST_DATASETS, shared, write_dataset
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipeline.runner import Runner
from stages.graph import PIPELINE
from stages.ingest.readers import write_kinect_csv
from stages.joint_angles import baxter as bx
from stages.joint_angles.geometry import arm_angles, body_frame, dh_arm, forward_arm, to_body, wrist_continuity
from stages.joint_angles.tracking import bridge, fill_gaps
from stages.types import KINECT_JOINTS


def wrap(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


# Away from the degeneracies: elevation within +-70 deg, elbow and wrist bent 20-160 deg.
angle_sets = st.tuples(st.floats(-np.pi, np.pi), st.floats(-1.2, 1.2), st.floats(-np.pi, np.pi),
                       st.floats(0.35, 2.8), st.floats(-np.pi, np.pi), st.floats(0.35, 2.8),
                       st.floats(-np.pi, np.pi))


@settings(max_examples=200, deadline=None)
@given(a=angle_sets, mirror=st.booleans())
def test_round_trip_recovers_the_angles(a, mirror):
    a = np.array([a])
    got, cond = arm_angles(forward_arm(a, mirror=mirror), mirror=mirror)
    assert np.abs(wrap(got - a)).max() < 1e-6
    assert (cond > 0.3).all()


@settings(max_examples=60, deadline=None)
@given(a=angle_sets, seed=st.integers(0, 2**31))
def test_the_body_frame_makes_angles_independent_of_the_sensor(a, seed):
    """A whole skeleton moved and turned anywhere in camera space gives the same angles."""
    rng = np.random.default_rng(seed)
    arm = forward_arm(np.array([a]), shoulder=np.array([0.09, 0.47, 0.0]))
    body = {"O": np.zeros((1, 3)), "A": np.array([[-0.18, 0.0, 0.0]]), **arm}
    R = Rotation.random(random_state=seed).as_matrix()
    t = rng.uniform(-2, 2, 3)
    cam = {k: v @ R.T + t for k, v in body.items()}
    Rb, s = body_frame(cam["O"], cam["A"], cam["C"])
    pts = {k: to_body(Rb, cam["O"], cam[k]) for k in "CDEHG"}
    got, _ = arm_angles(pts)
    assert np.abs(wrap(got - np.array([a]))).max() < 1e-9 and s[0] > 0.9


def test_noise_of_1_cm_bounds():
    """With 1 cm Gaussian noise on every joint (segments 28 / 25 / 8 cm), over 2000 random poses away from
    the degeneracies: 95 % of shoulder / elbow angle errors below 12 deg, of wrist and hand angles below
    50 deg (measured: 7.4, 5.4, 10.2, 9.0 / 27, 20, 44 deg; the hand is 8 cm long and the thumb 4 cm off
    its axis, so 1 cm of noise turns them by 10-15 deg, and the twists measured about them by more)."""
    rng = np.random.default_rng(0)
    n = 2000
    a = np.c_[rng.uniform(-np.pi, np.pi, n), rng.uniform(-1.0, 1.0, n), rng.uniform(-np.pi, np.pi, n),
              rng.uniform(0.6, 2.5, n), rng.uniform(-np.pi, np.pi, n), rng.uniform(0.6, 2.5, n),
              rng.uniform(-np.pi, np.pi, n)]
    pts = {k: v + rng.normal(0, 0.01, v.shape) for k, v in forward_arm(a).items()}
    err = np.rad2deg(np.abs(wrap(arm_angles(pts)[0] - a)))
    p95 = np.percentile(err, 95, axis=0)
    assert (p95[:4] < 12).all() and (p95[4:] < 50).all(), p95


def test_geometric_theta3_is_not_the_dh_chain_theta3():
    """One pose of a flexion-abduction-rotation DH arm: theta4 (elbow) agrees, theta3 does not."""
    q = np.array([[0.5, 0.3, 0.7, 1.0]])
    p = dh_arm(q)
    pts = {**p, "H": p["E"] + [0, 0, 0.08], "G": p["E"] + [0.03, 0, 0.0]}
    geo = arm_angles(pts)[0][0]
    assert geo[3] == pytest.approx(q[0, 3], abs=1e-12)
    assert abs(wrap(geo[2] - q[0, 2])) > 1.0


def test_mirrored_right_arm_gives_the_left_arms_angles():
    a = np.array([[0.4, -0.3, 0.8, 1.1, -0.5, 0.7, 0.2]])
    right = forward_arm(a, mirror=True)
    assert np.allclose(arm_angles(right, mirror=True)[0], a)
    assert not np.allclose(arm_angles(right, mirror=False)[0], a)


def test_wrist_continuity_crosses_a_straight_wrist_without_a_pi_jump():
    """The hand axis passes right by the forearm's: the raw theta5 jumps by ~pi; after continuity every
    step is small and the forward model gives the same points."""
    n = 101
    t6 = np.linspace(0.5, -0.5, n)  # the wrist bends through straight to the other side
    a = np.tile([0.3, -0.2, 0.5, 1.2, 0.4, 0.0, 0.1], (n, 1))
    a[:, 5] = np.abs(t6) + 1e-3
    a[t6 < 0, 4] += np.pi  # the same poses, as arm_angles reports them (theta6 >= 0)
    a[t6 < 0, 6] += np.pi
    raw = arm_angles(forward_arm(a))[0]
    assert np.abs(np.diff(np.unwrap(raw[:, 4]))).max() > 2.5
    fixed = wrist_continuity(raw)
    assert np.abs(np.diff(fixed, axis=0)).max() < 0.05
    P1, P2 = forward_arm(raw), forward_arm(fixed)
    assert all(np.allclose(P1[k], P2[k], atol=1e-9) for k in "DEHG")


def test_tracking_gaps_are_bridged_when_short_and_cut_when_long():
    t = np.arange(30) / 30.0
    pos = np.repeat(t[:, None, None], 1, axis=1) * np.ones((30, 1, 3))
    state = np.full((30, 1), 2, np.int8)
    state[5:7] = 1          # 2 inferred frames: interpolated
    state[15:26] = 0        # 11 untracked frames (0.4 s): cut
    bad = pos.copy()
    bad[5:7] = 9.0
    filled, keep, counts = fill_gaps(t, bad, state, max_gap_s=0.25, trust_inferred=False)
    assert np.allclose(filled[5:7], pos[5:7])
    assert keep.sum() == 30 - 11 and not keep[15:26].any()
    assert counts["frames_interpolated"] == 2 and counts["frames_cut"] == 11
    assert counts["inferred_joint_samples"] == 2 and counts["not_tracked_joint_samples"] == 11
    _, keep2, _ = fill_gaps(t, bad, state, max_gap_s=0.25, trust_inferred=True)
    assert keep2[5:7].all()


def test_bridge_interpolates_unwrapped_and_holds_at_the_ends():
    t = np.arange(6.0)
    ang = wrap(np.array([3.0, 3.1, 0.0, 3.3, 3.4, 0.0]))
    ok = np.array([True, True, False, True, True, False])
    out = bridge(t, ang, ok)
    assert np.allclose(out, [3.0, 3.1, 3.2, 3.3, 3.4, 3.4])
    assert np.isfinite(bridge(t, ang, np.zeros(6, bool))).all()


def test_urdf_forward_kinematics_equals_pybullet():
    rng = np.random.default_rng(1)
    lo, hi = bx.limits("left")
    q = rng.uniform(lo, hi, (25, 7))
    arm = bx.PyBulletArm()
    try:
        ax = arm.axes("left", q, ["left_upper_elbow", "left_upper_forearm", "left_wrist"])
    finally:
        arm.close()
    f = bx.chain("baxter", "torso", "left_hand_link").fk(q)
    for k, link in enumerate(["left_upper_elbow", "left_upper_forearm", "left_wrist"]):
        assert np.abs(f[link][0][..., :, 2] - ax[:, k]).max() < 1e-6


@pytest.mark.parametrize("side", ["left", "right"])
def test_geometric_mapping_inverts_the_robots_own_angles(side):
    """Baxter posed anywhere within its limits (away from a stretched elbow / wrist): its ideal skeleton's
    angles mapped back give the same segment directions (and the same joints, where they are defined)."""
    rng = np.random.default_rng(2)
    lo, hi = bx.limits(side)
    q = rng.uniform(lo + 0.3, hi - 0.3, (300, 7))
    q[:, 1] = rng.uniform(-1.4, 0.7, 300)  # theta2 is an elevation in +-90 deg: s1 < -pi/2 points backwards
    q[:, 3] = rng.uniform(0.4, 2.4, 300)
    q[:, 5] = rng.uniform(0.4, 1.8, 300)
    qg = bx.geometric(side, bx.robot_angles(side, q))
    assert np.abs(wrap(qg - q)).max() < 1e-9
    pq, pg = bx.robot_points(side, q), bx.robot_points(side, qg)
    assert all(np.allclose(pq[k], pg[k], atol=1e-9) for k in "DEHG")
    m = bx.geometric_map("left")
    assert m["sign"].tolist() == [-1, -1, 1, 1, 1, 1, 1]
    assert np.allclose(m["q_ref"] - m["sign"] * m["theta_ref"], [np.pi / 4, 0, np.pi, 0, 0, 0, 0], atol=1e-6)


def _stage(tmp_path, folder, **kw):
    r = Runner(PIPELINE, folder, tmp_path)
    r.run(only="joint_angles", **kw)
    manifest = json.loads((tmp_path / r.ds.name / "joint_angles" / "manifest.json").read_text())
    return r.refs["arm"].get(), r.refs["motions"].get(), r.refs["demos"].get(), manifest["metrics"]


def test_real_kinect_captures(tmp_path):
    """Every LabanotationSuite capture: no NaN; steps between frames that are not flagged bounded (30 deg
    for shoulder and elbow angles, 90 deg for the wrist and hand at 30 Hz); bone lengths of the filled and
    smoothed arm within the capture's own spread; retargeting error reported for both methods and the
    optimisation no worse than the geometric mapping."""
    shared("kinect_v2", "microsoft_labanotation")
    arm, motions, demos, metrics = _stage(tmp_path, TEST_DATASETS / "kinect_labanotation")
    assert arm.applied and len(arm.per_demo) == 5 and motions.kind == "joint"
    lim = bx.limits("left")
    for name, p, d in zip(arm.names, arm.per_demo, motions.demos):
        for k in ("angles", "q", "q_other", "points"):
            assert np.isfinite(p[k]).all(), (name, k)
        assert (d.values >= lim[0] - 1e-12).all() and (d.values <= lim[1] + 1e-12).all()
        steps = np.abs(np.diff(p["angles"], axis=0))
        steps[p["bridged"][1:] | p["bridged"][:-1]] = 0
        assert np.rad2deg(steps[:, :4]).max() < 30 and np.rad2deg(steps[:, 4:]).max() < 90, name
        raw = demos.positions(next(x for x in demos.demos if x.name == name))
        ok = next(x for x in demos.demos if x.name == name).tracking == 2
        for a, b, pa, pb in (("ShoulderLeft", "ElbowLeft", 0, 1), ("ElbowLeft", "WristLeft", 1, 2)):
            ia, ib = KINECT_JOINTS.index(a), KINECT_JOINTS.index(b)
            good = ok[:, ia] & ok[:, ib]
            L = np.linalg.norm(raw[good, ia] - raw[good, ib], axis=1)
            Lp = np.linalg.norm(p["points"][:, pa] - p["points"][:, pb], axis=1)
            assert L.min() - 0.005 <= Lp.min() and Lp.max() <= L.max() + 0.005, (name, a, b)
    err = metrics["summary"]["retargeting_error"]
    assert set(err) == {"geometric", "optimise"}
    assert err["optimise"]["forearm"]["median_deg"] <= err["geometric"]["forearm"]["median_deg"]
    assert metrics["summary"]["frames_clamped"] > 0  # Baxter cannot lower its arm straight down (s1)
    # the optimisation works inside the limits; it ends on the same s1 bound in most of those frames
    s1 = bx.JOINTS.index("s1")
    geo = sum(int(p["clamped"][:, s1].sum()) for p in arm.per_demo)
    opt = sum(int(bx.at_limit(p["q_other"], "left", {})[:, s1].sum()) for p in arm.per_demo)
    assert 0.5 * geo <= opt <= len(np.concatenate([p["q"] for p in arm.per_demo]))


def test_at_limit_marks_joints_on_a_bound_except_fixed_ones():
    lo, hi = bx.limits("left")
    q = np.tile(0.5 * (lo + hi), (3, 1))
    q[0, 1], q[1, 3], q[2, 6] = lo[1], hi[3] - 5e-5, hi[6]
    m = bx.at_limit(q, "left", {"w2": 0.0})
    assert m.sum() == 2 and m[0, 1] and m[1, 3] and not m[2, 6]


def test_generated_obstacle_dataset_runs_through_and_is_what_its_generator_writes(tmp_path):
    folder = ROOT / "datasets" / "baxter_obstacle"
    spec = importlib.util.spec_from_file_location("gen", folder / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    regen = tmp_path / "regen"
    regen.mkdir()
    gen.main(regen)
    files = sorted(p.name for p in folder.glob("demo_*.csv"))
    assert len(files) >= 5 and files == sorted(p.name for p in regen.iterdir())
    assert all(filecmp.cmp(folder / f, regen / f, shallow=False) for f in files)
    r = Runner(PIPELINE, folder, tmp_path / "out")
    r.run()
    arm = r.refs["arm"].get()
    demos = r.refs["demos"].get()
    assert sum(d.stats["dropped_frames"] for d in demos.demos) > 0
    assert sum(int((d.tracking == 1).sum()) for d in demos.demos) > 0
    for p in arm.per_demo:  # the person stays within Baxter's reach: geometric mapping is exact
        errs = p["other_error_upper"] if arm.method == "optimise" else p["error_upper"]
        assert np.rad2deg(np.percentile(errs, 95)) < 1.0
        assert np.rad2deg(np.median(p["error_fore"])) < 3.0
    assert (tmp_path / "out" / "baxter_obstacle" / "dmp" / "manifest.json").exists()


KINECT = """robot = "baxter"
space = "joint"
[source]
format = "kinect_csv"
files = ["a.csv"]
"""


def _capture(n=20, never=None):
    t = np.arange(n) / 30.0
    a = np.tile([0.5, -0.3, 0.4, 1.2, 0.3, 0.6, 0.2], (n, 1))
    a[:, 0] += np.linspace(0, 0.5, n)
    pos = np.zeros((n, 25, 3))
    arm = forward_arm(a, shoulder=np.array([0.18, 0.45, 0.0]))
    for k, j in (("C", "ShoulderLeft"), ("D", "ElbowLeft"), ("E", "WristLeft"), ("H", "HandLeft"),
                 ("G", "ThumbLeft"), ("F", "HandTipLeft")):
        pos[:, KINECT_JOINTS.index(j)] = arm[k]
    pos[:, KINECT_JOINTS.index("HipLeft")] = [0.09, -0.02, 0]
    pos[:, KINECT_JOINTS.index("HipRight")] = [-0.09, -0.02, 0]
    state = np.full((n, 25), 2, np.int8)
    if never:
        state[:, KINECT_JOINTS.index(never)] = 0
    return write_kinect_csv(t, pos, state, start_ticks=10**9)


@pytest.mark.parametrize("data,pattern", [
    (_capture(never="ElbowLeft"), r"a\.csv: joint\(s\) \['ElbowLeft'\] of the left arm are never tracked"),
    (_capture(n=1), r"a\.csv.*(1 sample|1 frame)"),
])
def test_bad_skeletons_exit_2_naming_the_file(tmp_path, data, pattern):
    import re

    from test_bad_input import invoke

    folder = write_dataset(tmp_path / "d", KINECT, {"a.csv": data})
    out = tmp_path / "out"
    code, err = invoke(folder, out)
    assert code == 2, err
    (line,) = [ln for ln in err.splitlines() if ln.startswith("error")]
    assert re.search(pattern, line), line
    assert not (out / "d" / "joint_angles").exists()


def test_a_clean_synthetic_capture_is_retargeted_exactly(tmp_path):
    """No noise, no gaps, inside Baxter's limits: the angles are the model's and both methods agree."""
    folder = write_dataset(tmp_path / "d", KINECT + "[params.joint_angles]\nsmoothing_window_s = 0\n",
                           {"a.csv": _capture(40)})
    arm, motions, _, metrics = _stage(tmp_path / "o", folder)
    p = arm.per_demo[0]
    expect = np.tile([0.5, -0.3, 0.4, 1.2, 0.3, 0.6, 0.2], (40, 1))
    expect[:, 0] += np.linspace(0, 0.5, 40)
    assert np.abs(wrap(p["angles"] - expect)).max() < 1e-6
    assert np.rad2deg(p["error_upper"]).max() < 1e-4 and np.rad2deg(p["error_fore"]).max() < 1e-4
    assert np.rad2deg(np.median(p["other_error_fore"])) < 0.5
    assert metrics["summary"]["frames_bridged"] == 0
