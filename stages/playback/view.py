"""The playback recording: per scenario (one tab each) the robot with its meshes moving in its world (sheet,
table, obstacles), the target path against the path the pen tip drew, tracking error and clearance over time,
each joint's speed against its limit, the failing instant marked, and the verdict in words."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from scipy.spatial.transform import Rotation

from stages import robot_view, robots
from stages.types import PlaybackResult
from stages.viewkit import palette

GOOD, BAD = (60, 180, 75), (230, 50, 50)
STILL = "/robot_still"  # the links that do not move in any scenario, shared by every tab


def _eye(path: np.ndarray) -> rrb.EyeControls3D:
    """A camera in front of the robot and above it, looking at the movement with the robot behind it (the
    viewer's default looks from wherever the bounding box puts it, often behind Baxter's torso)."""
    centre = (path.min(0) + path.max(0)) / 2
    target = np.array([0.6 * centre[0], 0.6 * centre[1], centre[2]])
    ahead = np.array([centre[0], centre[1], 0.0])
    ahead = ahead / np.linalg.norm(ahead) if np.linalg.norm(ahead) > 1e-6 else np.array([1.0, 0.0, 0.0])
    side = Rotation.from_euler("z", 35, degrees=True).apply(ahead)
    dist = max(1.8, 3.0 * float(np.ptp(path, axis=0).max()))
    el = np.radians(30)
    eye = target + dist * (np.cos(el) * side + np.sin(el) * np.array([0.0, 0.0, 1.0]))
    return rrb.EyeControls3D(position=eye, look_target=target, eye_up=[0.0, 0.0, 1.0])


def _static_links(robot, arrays) -> dict:
    """Links that stand still in every scenario (Baxter's pedestal, torso, head, parked arm): link -> pose (7,).

    Their meshes are logged once, not once per scenario: Baxter's are 12 MB of the 18."""
    out = {}
    for link in dict.fromkeys(v.link for v in robots.visuals(robot)):
        frames = [a.get(f"frame:{link}") for a in arrays]
        if not frames or any(f is None or not len(f) for f in frames):
            continue
        ref = frames[0][0]
        if all(np.abs(f - ref).max() < 1e-6 for f in frames):
            out[link] = ref
    return out


def _robot(rec, root, robot, arrays, static):
    """The moving links' meshes under ``root``, their frames posed per frame."""
    times = rr.TimeColumn("time", duration=arrays["frames_time"])
    moving = [lk for lk in dict.fromkeys(v.link for v in robots.visuals(robot))
              if lk not in static and f"frame:{lk}" in arrays]
    robot_view.meshes(rec, root, robot, moving)
    robot_view.pose(rec, root, {link: arrays[f"frame:{link}"] for link in moving}, times)


def record(rec: rr.RecordingStream, *, outputs, **_) -> rrb.Blueprint:
    res: PlaybackResult = outputs["playback"]
    tabs = []
    static = _static_links(res.robot, res.arrays)
    if static:
        rec.log(STILL, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        robot_view.meshes(rec, STILL, res.robot, static)
        robot_view.pose(rec, STILL, static)
    for k, (a, d) in enumerate(zip(res.arrays, res.info)):
        name = d["name"]
        root = f"/scenarios/{name}"
        v = d["verdict"]
        met = v["outcome"] == d["expect"]
        rec.log(f"{root}/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        _robot(rec, f"{root}/world/robot", res.robot, a, static)
        for b in d["bodies"]:
            color = (255, 80, 80, 140) if b["obstacle"] else (200, 190, 160, 200)
            if b["kind"] == "box":
                rec.log(f"{root}/world/bodies/{b['name']}", rr.Boxes3D(
                    centers=[b["center"]], sizes=[b["size"]], quaternions=[rr.Quaternion(xyzw=b["orientation"])],
                    colors=[color], fill_mode="solid", labels=[b["name"]], show_labels=False), static=True)
            else:
                rec.log(f"{root}/world/bodies/{b['name']}", rr.Ellipsoids3D(
                    centers=[b["center"]], half_sizes=[[b["size"][0]] * 3], colors=[color], fill_mode="solid"),
                    static=True)
        times = rr.TimeColumn("time", duration=a["time"])
        rec.log(f"{root}/world/target_path", rr.LineStrips3D([a["tip_target"]], radii=0.0015,
                                                             colors=[(120, 120, 255)]), static=True)
        rec.log(f"{root}/world/drawn_path", rr.LineStrips3D([a["tip"]], radii=0.001, colors=[(20, 20, 20)]),
                static=True)
        rec.send_columns(f"{root}/world/tip", indexes=[times],
                         columns=rr.Points3D.columns(positions=a["tip"], radii=[0.006] * len(a["time"])))
        err = np.linalg.norm(a["tip"] - a["tip_target"], axis=1) * 1e3
        rec.log(f"{root}/plots/tracking", rr.SeriesLines(names="pen tip / end effector error [mm]",
                                                         colors=[(31, 119, 180)]), static=True)
        rec.send_columns(f"{root}/plots/tracking", indexes=[times], columns=rr.Scalars.columns(scalars=err))
        ct = rr.TimeColumn("time", duration=a["check_time"])
        for b, ob in enumerate(d["obstacles"]):
            path = f"{root}/plots/clearance/{ob}"
            rec.log(path, rr.SeriesLines(names=f"clearance to {ob} [cm]", colors=[palette(b)]), static=True)
            c = np.where(np.isfinite(a["clearance"][:, b]), a["clearance"][:, b], np.nan) * 100  # inf: > 1 m
            rec.send_columns(path, indexes=[ct], columns=rr.Scalars.columns(scalars=c))
        if d["obstacles"]:
            rec.log(f"{root}/plots/clearance/required", rr.SeriesLines(names="required [cm]", colors=[BAD]),
                    static=True)
            rec.send_columns(f"{root}/plots/clearance/required", indexes=[ct], columns=rr.Scalars.columns(
                scalars=np.full(len(a["check_time"]), 100 * d["required_clearance_m"])))
        cmd_t = rr.TimeColumn("time", duration=a["t_cmd"])
        for j, joint in enumerate(d["joints"]):
            limit = d["rated_speed"].get(joint)
            if not limit:
                continue
            path = f"{root}/plots/speed/{joint}"
            rec.log(path, rr.SeriesLines(names=f"{joint} |speed| / limit", colors=[palette(j)]), static=True)
            rec.send_columns(path, indexes=[cmd_t], columns=rr.Scalars.columns(
                scalars=np.abs(a["qd_cmd"][:, j]) / limit))
        rec.log(f"{root}/plots/speed/limit", rr.SeriesLines(names="limit", colors=[BAD]), static=True)
        rec.send_columns(f"{root}/plots/speed/limit", indexes=[cmd_t],
                         columns=rr.Scalars.columns(scalars=np.ones(len(a["t_cmd"]))))
        if v["outcome"] == "failure" and v.get("when") is not None:
            i = int(np.clip(np.searchsorted(a["time"], v["when"]), 0, len(a["time"]) - 1))
            rec.log(f"{root}/world/failed_here", rr.Points3D([a["tip"][i]], radii=0.015, colors=[BAD],
                                                              labels=[v["reason"][:80]]), static=True)
            rec.set_time("time", duration=float(v["when"]))
            rec.log(f"{root}/log", rr.TextLog(v["reason"], level=rr.TextLogLevel.WARN))
        lines = [f"# {name}: {v['outcome']} (expected {d['expect']}) - {'met' if met else 'MISSED'}",
                 d["description"], "", f"**{v['reason']}**", "", "| check | result |", "|---|---|"]
        lines += [f"| {c['check']} | {'pass' if c['passed'] else 'FAIL'}: {c['message']} |" for c in d["checks"]]
        for ob, o in (d.get("summary") or {}).get("obstacles", {}).items():
            if o["least_clearance_m"] is not None:
                lines += ["", f"Obstacle {ob} ({o['height_m'] * 100:.0f} cm high): nearest {o['nearest_link']}, "
                          f"{o['least_clearance_m'] * 100:.1f} cm, "
                          + ("over its top" if o["passes"] == "over" else "beside it")]
        if "widening" in d["figures"]:
            w = d["figures"]["widening"]
            lines += ["", f"Widening: amplitude x{w['amplitude']:.3f} ("
                      + ", ".join(f"{j} +{r:.3f} rad" for j, r in w["widening_rad"].items()) + ")"]
        rec.log(f"{root}/verdict", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)
        plots = [rrb.TimeSeriesView(origin=f"{root}/plots/tracking", name="tracking error [mm]")]
        if d["obstacles"]:
            plots.append(rrb.TimeSeriesView(origin=f"{root}/plots/clearance", name="clearance [cm]"))
        plots.append(rrb.TimeSeriesView(origin=f"{root}/plots/speed", name="joint speed / rated"))
        tabs.append(rrb.Horizontal(
            rrb.Spatial3DView(origin=f"{root}/world", contents=[f"{root}/world/**", f"{STILL}/**"],
                              name=f"{name}: robot, target (blue) and drawn path", eye_controls=_eye(a["tip"])),
            rrb.Vertical(rrb.TextDocumentView(origin=f"{root}/verdict", name="verdict"), *plots),
            column_shares=[3, 2], name=f"{name} ({'ok' if met else 'MISSED'})"))
    return rrb.Blueprint(rrb.Tabs(*tabs), collapse_panels=True)
