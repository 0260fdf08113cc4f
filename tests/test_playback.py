"""Playback: the checks (numpy), the sheet placement, and PyBullet runs whose verdict is known beforehand."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import LASA_LINE, ROOT, write_dataset
from hypothesis import given, settings
from hypothesis import strategies as st

from stages.playback import checks as ck
from stages.playback import run as playback
from stages.playback.scene import Solid, placement
from stages.schema import Body, Plane, PlaybackParams, Scenario
from stages.types import DmpResult, Rollout


def _line(p0, p1, duration=2.0, rate=100.0, name="line"):
    """A straight move from p0 to p1 (a 2-D drawing, or joint values) with a minimum-jerk profile, as a DMP
    rollout would carry it."""
    t = np.arange(int(duration * rate) + 1) / rate
    s = t / duration
    h = 10 * s**3 - 15 * s**4 + 6 * s**5
    x = np.asarray(p0) + np.outer(h, np.subtract(p1, p0))
    v = np.gradient(x, t, axis=0)
    return Rollout(name, t, x, v, np.gradient(v, t, axis=0), np.inf, x[0], x[-1])


def _dmp(*rollouts, channels=("x", "y")):
    return DmpResult(channels=channels, units=("m",) * len(channels), encoding="rbf",
                     rollouts=(rollouts[0].renamed("reproduction"), *rollouts))


SHEET = Plane(origin=(0.55, 0.0, 0.20), x_axis=(0.0, 1.0, 0.0), scale=1.0)


@given(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.sampled_from([(0, 0, 1), (-1, 0, 0), (0, 1, 1)]))
@settings(max_examples=50, deadline=None)
def test_placement_is_a_rigid_map_onto_the_plane(x, y, normal):
    pl = Plane(origin=(0.6, 0.1, 0.4), normal=normal, x_axis=(0, 1, 0) if normal != (0, 1, 1) else (1, 0, 0))
    P = placement(pl, np.array([[0.0, 0.0], [0.1, 0.05]]))
    w = P.world(np.array([[x, y]]))
    u = P.in_plane(w)
    assert abs(u[0, 2]) < 1e-12  # on the plane
    np.testing.assert_allclose(u[0, :2], (np.array([x, y]) - P.centre) * P.scale, atol=1e-12)
    assert abs(np.linalg.det(np.stack([P.ex, P.ey, P.n]))) == pytest.approx(1.0)


def test_fit_fills_the_sheet_less_its_margin():
    ref = np.array([[0.0, 0.0], [0.047, 0.01]])
    P = placement(Plane(origin=(0.5, 0, 0.2), scale="fit"), ref)
    assert P.scale == pytest.approx((0.297 - 0.02) / 0.047)
    span = P.in_plane(P.world(ref))
    assert np.ptp(span[:, 0]) == pytest.approx(0.277) and np.ptp(span[:, 1]) < 0.19


def test_speed_check_names_joint_time_and_limit():
    t = np.linspace(0, 1, 101)
    Q = np.stack([np.sin(2 * np.pi * t), 3.0 * np.sin(2 * np.pi * t)], axis=1)  # peak 6.3 and 18.8 rad/s
    V, _ = ck.joint_rates(t, Q)
    c = ck.speed_limits(t, V, ("a", "b"), {"a": 10.0, "b": 10.0}, 1.0)
    assert not c["passed"] and c["where"] == "b" and c["message"].startswith("joint b at 0.50 s: 18.8")
    assert "limit 10.00" in c["message"]
    assert ck.speed_limits(t, V, ("a", "b"), {"a": 10.0, "b": 20.0}, 1.0)["passed"]
    v = ck.verdict([c, ck.tracking(t, np.full(101, 1.0), 0.0, 1e-3)])
    assert v["outcome"] == "failure" and v["failed_check"] == "speed_limit"  # the command before the tracking


def test_pen_contact_and_clearance_checks():
    t = np.linspace(0, 1, 11)
    assert ck.pen_contact(t, np.full(11, 5e-4), 1e-3)["passed"]
    c = ck.pen_contact(t, np.r_[np.zeros(10), 2e-3], 1e-3)
    assert not c["passed"] and "2.00 mm above the sheet at 1.00 s" in c["message"]
    D = np.array([[0.05], [0.01], [0.03]])
    c = ck.clearance(t[:3], D, ["box"], [["w"], ["wrist"], ["w"]], 0.02)
    assert not c["passed"] and c["when"] == pytest.approx(0.1) and "wrist" in c["message"]


def test_a_straight_line_is_drawn_within_half_a_millimetre():
    r = _line((0.0, 0.0), (0.10, 0.05), name="draw")
    out, metrics = playback(_dmp(r), params=PlaybackParams(), scenarios=(Scenario(name="draw", expect="success"),),
                            space="cartesian", robot="kuka_iiwa", plane=SHEET, bodies=())
    f = metrics["scenarios"]["draw"]
    assert f["outcome"] == "success", f["reason"]
    assert f["tip_rmse_in_plane_m"] < 5e-4 and f["tip_max_normal_m"] < 1e-3
    v = out["playback"].verdicts()
    assert v[0]["met"] and v[0]["scenario"] == "draw"


def test_verdicts_that_must_fail_do():
    """Too fast for the iiwa's rated axis speeds, a goal out of reach, an obstacle on the path."""
    fast = _line((0.0, 0.0), (0.15, 0.0), duration=0.15, name="fast")
    far = _line((0.0, 0.0), (1.5, 0.0), duration=3.0, name="far")
    line = _line((0.0, 0.0), (0.15, 0.0), duration=2.0, name="blocked")
    wall = Body(name="wall", kind="box", center=(0.55, 0.0, 0.30), size=(0.02, 0.02, 0.15))
    scen = (Scenario(name="fast", expect="failure"), Scenario(name="far", expect="failure"),
            Scenario(name="blocked", expect="failure", bodies=(wall,)))
    out, metrics = playback(_dmp(fast, far, line), params=PlaybackParams(), scenarios=scen, space="cartesian",
                            robot="kuka_iiwa", plane=SHEET, bodies=())
    s = metrics["scenarios"]
    assert s["fast"]["outcome"] == "failure" and "rad/s, limit" in s["fast"]["reason"]
    assert s["far"]["outcome"] == "failure" and "out of reach" in s["far"]["reason"]
    assert s["blocked"]["outcome"] == "failure" and "wall" in s["blocked"]["reason"]
    assert all(v["met"] for v in out["playback"].verdicts())


LASA = 'name = "d"\nchannels = ["x", "y"]\n' + LASA_LINE + '''[[scenarios]]
name = "too_fast"
description = "twenty times faster: beyond the rated axis speeds"
time_scale = 20.0
expect = "success"
'''


def test_a_missed_expectation_is_exit_3_with_a_table(tmp_path, run_lfd):
    folder = write_dataset(tmp_path / "d", LASA)
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out")
    assert code == 3, err
    assert "too_fast" in err and "MISSED" in err and "rad/s, limit" in err
    report = json.loads((tmp_path / "out" / "d" / "report.json").read_text())
    assert report["all_met"] is False
    got = {s["name"]: s["verdict"] for s in report["scenarios"]}
    assert got["reproduce"]["met"] is True and got["too_fast"]["met"] is False


def test_an_unchecked_scenario_is_not_success(tmp_path, run_lfd):
    folder = write_dataset(tmp_path / "d", LASA.replace("time_scale = 20.0\n", ""))
    code, _, err = run_lfd("run", folder, "--out", tmp_path / "out", "--only", "dmp")
    report = json.loads((tmp_path / "out" / "d" / "report.json").read_text())
    assert code == 0  # --only: the user stopped early on purpose; the warning says what is unchecked
    assert report["all_met"] is False and report["unjudged"] == 2 and "not checked" in err


@given(st.floats(0.01, 0.5), st.floats(0.01, 0.5), st.floats(0.01, 0.5), st.floats(-3.1, 3.1), st.floats(-1.5, 1.5))
@settings(max_examples=50, deadline=None)
def test_a_box_spans_the_heights_of_its_corners(a, b, c, yaw, pitch):
    from scipy.spatial.transform import Rotation
    rot = Rotation.from_euler("zy", [yaw, pitch])
    box = Solid("b", "box", np.array([0.3, -0.2, 0.5]), np.array([a, b, c]), rot.as_quat(), True)
    corners = np.array([[sx * a, sy * b, sz * c] for sx in (-.5, .5) for sy in (-.5, .5) for sz in (-.5, .5)])
    z = rot.apply(corners)[:, 2] + 0.5
    assert np.allclose(box.z_range(), (z.min(), z.max()), atol=1e-12)


@pytest.mark.parametrize("name", ["baxter_obstacle", "baxter_obstacle_fixed"])
def test_the_shipped_baxter_experiments_meet_every_expectation(tmp_path, run_lfd, name):
    """The paper's section 4.1 end to end: the raw movement clears the demonstrated 0.12 m box and fails the
    higher ones; widened, it clears each by the required 2 cm; report.json's table says so."""
    code, _, err = run_lfd("run", ROOT / "datasets" / name, "--out", tmp_path)
    assert code == 0, err
    report = json.loads((tmp_path / name / "report.json").read_text())
    assert report["all_met"] is True
    rows = {r["scenario"]: r for r in report["table"]}
    for scen, row in rows.items():
        (ob,) = row["obstacles"].values()
        assert ob["nearest_link"].startswith("left_") and ob["passes"] in ("over", "beside")
        if scen.startswith("widened_"):
            assert row["outcome"] == "success" and ob["least_clearance_m"] >= 0.02
            assert 1.0 <= row["amplitude"] <= 4.0 and set(row["widening_rad"]) == set(row["widen"])
        elif scen.startswith("raw_"):
            assert ob["height_m"] > 0.12 and row["outcome"] == "failure" and ob["least_clearance_m"] < 0.02
    assert rows["reproduce"]["outcome"] == "success"
    if name == "baxter_obstacle":  # s1 free: the widened arm goes over every box (Fig. 6d)
        assert all(r["obstacles"][f"box_{s[8:]}"]["passes"] == "over" for s, r in rows.items()
                   if s.startswith("widened_"))
    else:  # s1 held: the 2x movement stays within its ratings; widening never touches s1
        assert rows["faster_2x"]["max_speed_over_rated"] < 1.0
        assert all("left_s1" not in (r["widen"] or ()) for r in rows.values())


def test_baxter_folding_its_forearm_into_its_torso_is_a_self_collision():
    """The torso is checked as convex parts: its hull would cover the shoulders; no part may be skipped."""
    from stages.robots import BAXTER_UNTUCKED

    joints = tuple(f"left_{k}" for k in ("s0", "s1", "e0", "e1", "w0", "w1", "w2"))
    rest = [BAXTER_UNTUCKED["left"][j[5:]] for j in joints]
    into = [0.44, 0.81, -0.36, 2.5, 0.0, 0.0, 0.74]  # elbow fully bent, the forearm across the torso's side
    beside = [0.6, -0.3, -1.19, 1.2, 0.67, 1.03, -0.5]  # the arm out in front, clear of the body
    dmp = DmpResult(channels=joints, units=("rad",) * 7, encoding="rbf",
                    rollouts=(_line(rest, beside, 3.0, name="reproduction"), _line(rest, beside, 3.0, name="out"),
                              _line(rest, into, 3.0, name="fold")))
    scen = (Scenario(name="out", expect="success"), Scenario(name="fold", expect="failure"))
    _, metrics = playback(dmp, params=PlaybackParams(), scenarios=scen, space="joint", robot="baxter",
                          plane=None, bodies=())
    s = metrics["scenarios"]
    assert s["out"]["outcome"] == "success", s["out"]["reason"]
    assert s["fold"]["outcome"] == "failure" and "self-collision" in s["fold"]["reason"]
    assert "torso" in s["fold"]["reason"]
