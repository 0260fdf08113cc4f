"""The joint_angles recording, per demo: the person's skeleton (bones) in the body frame with the body
axes, beside Baxter with its meshes posed by the mapped joints (the URDF's forward kinematics; the driven
arm's meshes decimated to 15 % of their faces, since they are logged once per demo; the rest of Baxter, which
does not move, full and once for all demos) and the driven arm's joint frames; the seven angles and the seven
joints as time series with bridged and clamped frames marked, each joint's limits as lines; the retargeting
error over time. Both figures share Baxter's torso convention (x forward, y left, z up) so they stand side by
side."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stages import plotkit, robot_view, robots
from stages.joint_angles import baxter as bx
from stages.joint_angles.geometry import ANGLES
from stages.robots import chain
from stages.types import KINECT_BONES, ArmAngles, Demonstrations
from stages.viewkit import palette

TIMELINE = "time"
PERSON_OFFSET = np.array([0.0, -1.2, 0.0])  # the person stands 1.2 m to Baxter's right in the view
AXIS_COLORS = [(230, 60, 60), (60, 200, 60), (70, 110, 255)]
STILL = "/world/baxter_still"  # the links no demo moves (torso, pedestal, head, the other arm), shared by every tab
ARM_KEEP = 0.15  # fraction of faces kept on the driven arm's meshes (logged once per demo)


def _marks(rec, path: str, t: np.ndarray, v: np.ndarray, mask: np.ndarray, color, name: str) -> None:
    rec.log(path, rr.SeriesPoints(names=name, colors=[color], markers="cross", marker_sizes=4.0), static=True)
    if mask.any():
        rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=t[mask])],
                         columns=rr.Scalars.columns(scalars=v[mask]))


def _series(rec, path: str, t: np.ndarray, v: np.ndarray, name: str, color) -> None:
    rec.log(path, rr.SeriesLines(names=name, colors=[color]), static=True)
    rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=t)], columns=rr.Scalars.columns(scalars=v))


def record(rec: rr.RecordingStream, *, outputs, inputs, params=None, **_) -> rrb.Blueprint:
    arm: ArmAngles = outputs["arm"]
    if not arm.applied:
        rec.log("/note", rr.TextDocument("joint_angles passed its input through (not a skeleton in joint space)."),
                static=True)
        return rrb.Blueprint(rrb.TextDocumentView(origin="/note", name="joint_angles: not applied"))
    demos: Demonstrations = inputs["demos"]
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    ch = chain("baxter", "torso", f"{arm.side}_hand_link")
    index = {j: i for i, j in enumerate(demos.joints)}
    bones = [(index[a], index[b]) for a, b in KINECT_BONES if a in index and b in index]
    by_name = {d.name: d for d in demos.demos}
    # Baxter's meshes: the driven arm's links (those below the arm mount) per demo, the rest once.
    driven = [lk for lk in robot_view.link_names("baxter") if lk in bx_links(arm.side)]
    parked = {f"{s}_{j}": v for s, pose in robots.BAXTER_UNTUCKED.items() if s != arm.side for j, v in pose.items()}
    still = [lk for lk in robot_view.link_names("baxter") if lk not in driven]
    robot_view.meshes(rec, STILL, "baxter", still)
    still_frames = robot_view.fk_frames("baxter", "torso", still, parked, 1)
    robot_view.pose(rec, STILL, {lk: f[0] for lk, f in still_frames.items()})
    limits = plotkit.channel_limits("baxter", arm.joints)
    for k, (name, p) in enumerate(zip(arm.names, arm.per_demo)):
        t = p["time"]
        for i in range(7):
            _series(rec, f"/plots/{name}/angles/{ANGLES[i]}", t, p["angles"][:, i], ANGLES[i], palette(i))
            _marks(rec, f"/plots/{name}/angles/{ANGLES[i]}_bridged", t, p["angles"][:, i], p["bridged"][:, i],
                   (255, 255, 255), f"{ANGLES[i]} bridged")
            j = arm.joints[i]
            _series(rec, f"/plots/{name}/joints/{j}", t, p["q"][:, i], j, palette(i))
            _marks(rec, f"/plots/{name}/joints/{j}_clamped", t, p["q"][:, i], p["clamped"][:, i], (255, 60, 60),
                   f"{j} clamped")
            # Seven joints share the plot: only the limits a joint comes near (within 10 % of its range) are drawn.
            if j in limits and _near_limit(p["q"][:, i], *limits[j]):
                plotkit.limit_lines(rec, f"/plots/{name}/joints/{j}", float(t[0]), float(t[-1]), *limits[j],
                                    what=f"{j} limit")
        other = "optimise" if arm.method == "geometric" else "geometric"
        for key, label, c in (("error_upper", f"upper arm ({arm.method})", (31, 119, 180)),
                              ("error_fore", f"forearm ({arm.method})", (255, 127, 14)),
                              ("other_error_upper", f"upper arm ({other})", (120, 170, 220)),
                              ("other_error_fore", f"forearm ({other})", (250, 190, 120))):
            if np.isfinite(p[key]).any():
                _series(rec, f"/plots/{name}/error/{key}", t, np.rad2deg(p[key]), label + " [deg]", c)
        # 3-D: the person in the body frame (turned into the torso convention), Baxter with its joints.
        d = by_name[name]
        raw = demos.positions(d)[p["frames"]]
        body = np.einsum("nij,nkj->nki", p["frame_rotation"], raw - p["frame_origin"][:, None])
        person = bx.body_to_torso(body) + PERSON_OFFSET
        arm_pts = bx.body_to_torso(p["points"]) + PERSON_OFFSET
        fk = ch.fk(p["q"])
        joint_frames = [lk for lk, typ in zip(ch.children, ch.types) if typ != "fixed"]
        base = f"/world/{name}"
        q_of = dict(zip(arm.joints, p["q"].T))
        robot_view.meshes(rec, f"{base}/baxter", "baxter", driven, keep=ARM_KEEP)
        robot_view.pose(rec, f"{base}/baxter", robot_view.fk_frames("baxter", "torso", driven, q_of, len(t)),
                        rr.TimeColumn(TIMELINE, duration=t))
        # The person is drawn in their body frame (origin HipLeft), so its axes never move.
        rec.log(f"{base}/person/body_frame", rr.Arrows3D(origins=[PERSON_OFFSET] * 3,
                                                         vectors=bx.body_to_torso(np.eye(3)) * 0.25,
                                                         colors=AXIS_COLORS, labels=["x", "y", "z"]), static=True)
        for f in range(len(t)):
            rec.set_time(TIMELINE, duration=float(t[f]))
            rec.log(f"{base}/person/bones", rr.LineStrips3D([[person[f, a], person[f, b]] for a, b in bones],
                                                           colors=[palette(k)], radii=0.008))
            rec.log(f"{base}/person/arm", rr.LineStrips3D([arm_pts[f, :4]], colors=[(255, 220, 60)], radii=0.014))
            origins, vecs, cols = [], [], []
            for lk in joint_frames:
                R, pos = fk[lk][0][f], fk[lk][1][f]
                for a in range(3):
                    origins.append(pos)
                    vecs.append(R[:, a] * 0.08)
                    cols.append(AXIS_COLORS[a])
            rec.log(f"{base}/joint_frames", rr.Arrows3D(origins=origins, vectors=vecs, colors=cols))
    return blueprint(arm)


def _near_limit(q, lo, hi, frac=0.1) -> bool:
    return bool(len(q)) and (np.nanmin(q) <= lo + frac * (hi - lo) or np.nanmax(q) >= hi - frac * (hi - lo))


def bx_links(side: str) -> set[str]:
    """The links the driven arm moves: every link below its arm mount in the URDF."""
    import xml.etree.ElementTree as ET

    root = ET.parse(robots.urdf_path("baxter")).getroot()
    children = {}
    for j in root.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
    out, todo = set(), [f"{side}_arm_mount"]
    while todo:
        lk = todo.pop()
        out.add(lk)
        todo += children.get(lk, [])
    return out


def blueprint(arm: ArmAngles) -> rrb.Blueprint:
    tabs = []
    eye = rrb.EyeControls3D(position=[2.4, -0.9, 1.2], look_target=[0.3, -0.6, 0.3], eye_up=[0, 0, 1])
    for name in arm.names:
        plots = rrb.Vertical(
            rrb.TimeSeriesView(origin=f"/plots/{name}/angles", name="the person's arm angles [rad], x = bridged"),
            rrb.TimeSeriesView(origin=f"/plots/{name}/joints",
                               name="Baxter's joints [rad] (limits drawn where near), x = clamped"),
            rrb.TimeSeriesView(origin=f"/plots/{name}/error", name="retargeting error [deg]"))
        tabs.append(rrb.Horizontal(rrb.Spatial3DView(origin="/world", contents=[f"/world/{name}/**", f"{STILL}/**"],
                                                     name=f"{name}: the person (left) and Baxter", eye_controls=eye),
                                   plots, column_shares=[3, 2], name=name))
    return rrb.Blueprint(rrb.Tabs(*tabs))
