"""The joint_angles recording, per demo: the person's skeleton (bones) in the body frame with the body
axes and the arm's segment frames, beside Baxter posed with the mapped joints (its chain of joint frames
from the URDF); the seven angles and the seven joints as time series with bridged and clamped frames
marked; the retargeting error over time. Both figures share Baxter's torso convention (x forward, y
left, z up) so they stand side by side."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stages.joint_angles import baxter as bx
from stages.joint_angles.geometry import ANGLES
from stages.robots import chain
from stages.types import KINECT_BONES, ArmAngles, Demonstrations
from stages.viewkit import palette

TIMELINE = "time"
PERSON_OFFSET = np.array([0.0, -1.2, 0.0])  # the person stands 1.2 m to Baxter's right in the view
AXIS_COLORS = [(230, 60, 60), (60, 200, 60), (70, 110, 255)]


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
        return rrb.Blueprint(rrb.TextDocumentView(origin="/note"), collapse_panels=False)
    demos: Demonstrations = inputs["demos"]
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    ch = chain("baxter", "torso", f"{arm.side}_hand_link")
    index = {j: i for i, j in enumerate(demos.joints)}
    bones = [(index[a], index[b]) for a, b in KINECT_BONES if a in index and b in index]
    by_name = {d.name: d for d in demos.demos}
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
        links = [ch.base] + list(ch.children)
        robot = np.stack([fk[lk][1] for lk in links], axis=1)
        joint_frames = [lk for lk, typ in zip(ch.children, ch.types) if typ != "fixed"]
        base = f"/world/{name}"
        rec.log(f"{base}/baxter/torso", rr.Boxes3D(centers=[[0, 0, 0.2]], half_sizes=[[0.12, 0.16, 0.3]],
                                                    colors=[(90, 90, 90)]), static=True)
        # The person is drawn in their body frame (origin HipLeft), so its axes never move.
        rec.log(f"{base}/person/body_frame", rr.Arrows3D(origins=[PERSON_OFFSET] * 3,
                                                         vectors=bx.body_to_torso(np.eye(3)) * 0.25,
                                                         colors=AXIS_COLORS, labels=["x", "y", "z"]), static=True)
        for f in range(len(t)):
            rec.set_time(TIMELINE, duration=float(t[f]))
            rec.log(f"{base}/person/bones", rr.LineStrips3D([[person[f, a], person[f, b]] for a, b in bones],
                                                           colors=[palette(k)], radii=0.008))
            rec.log(f"{base}/person/arm", rr.LineStrips3D([arm_pts[f, :4]], colors=[(255, 220, 60)], radii=0.014))
            rec.log(f"{base}/baxter/arm", rr.LineStrips3D([robot[f]], colors=[(200, 30, 30)], radii=0.02))
            origins, vecs, cols = [], [], []
            for lk in joint_frames:
                R, pos = fk[lk][0][f], fk[lk][1][f]
                for a in range(3):
                    origins.append(pos)
                    vecs.append(R[:, a] * 0.08)
                    cols.append(AXIS_COLORS[a])
            rec.log(f"{base}/baxter/joint_frames", rr.Arrows3D(origins=origins, vectors=vecs, colors=cols))
    return blueprint(arm)


def blueprint(arm: ArmAngles) -> rrb.Blueprint:
    tabs = []
    for name in arm.names:
        plots = rrb.Vertical(
            rrb.TimeSeriesView(origin=f"/plots/{name}/angles", name="human angles (rad), x = bridged"),
            rrb.TimeSeriesView(origin=f"/plots/{name}/joints", name="Baxter joints (rad), x = clamped"),
            rrb.TimeSeriesView(origin=f"/plots/{name}/error", name="retargeting error (deg)"))
        tabs.append(rrb.Horizontal(rrb.Spatial3DView(origin="/world", contents=f"/world/{name}/**",
                                                     name=f"{name}: person and Baxter"),
                                   plots, column_shares=[3, 2], name=name))
    return rrb.Blueprint(rrb.Tabs(*tabs), collapse_panels=False)
