"""The ingest recording: every demo's channels as time series and, for Cartesian and skeleton sources,
the paths (and bones, frame by frame) in 3-D. Imported only by the runner (it needs rerun)."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stages import plotkit
from stages.plotkit import UI
from stages.types import INFERRED, KINECT_BONES, KINECT_JOINTS, NOT_TRACKED, Demonstrations
from stages.viewkit import palette, unit_of, xyz

TIMELINE = "time"
#: Joints whose coordinates are plotted for skeletons (all 75 channels in one plot are unreadable).
ARM_JOINTS = ("ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
              "ShoulderRight", "ElbowRight", "WristRight", "HandRight")
STATE_COLORS = {2: (60, 200, 90), INFERRED: (250, 190, 40), NOT_TRACKED: (230, 50, 50)}



def _plotted_channels(demos: Demonstrations) -> list[int]:
    if demos.kind != "skeleton":
        return list(range(len(demos.channels)))
    return [i for i, c in enumerate(demos.channels) if c.split(".")[0] in ARM_JOINTS]


def _xyz(demos: Demonstrations, values: np.ndarray) -> np.ndarray | None:
    return xyz(demos.channels, values) if demos.kind == "cartesian" else None


def record(rec: rr.RecordingStream, *, outputs, inputs=None, params=None, robot=None, **_) -> rrb.Blueprint:
    demos: Demonstrations = outputs["demos"]
    plotted = _plotted_channels(demos)
    limits = plotkit.channel_limits(robot, demos.channels) if demos.kind == "joint" else {}
    # Kinect camera space is x left, y up, z away from the sensor; robot frames are z up. Telling the
    # viewer makes it orbit around the right "up".
    camera = demos.kind == "skeleton" or bool(demos.joints)  # skeletons, or paths taken from them
    rec.log("/world", rr.ViewCoordinates.LUF if camera else rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for k, d in enumerate(demos.demos):
        times = rr.TimeColumn(TIMELINE, duration=d.time)
        for i in plotted:
            path = f"/plots/{d.name}/{demos.channels[i]}"
            rec.log(path, rr.SeriesLines(names=f"{demos.channels[i]} [{demos.units[i]}]",
                                         colors=[palette(i)]), static=True)
            rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=d.values[:, i]))
            if demos.channels[i] in limits:
                plotkit.beyond_marks(rec, f"{path}/beyond", d.time, d.values[:, i], *limits[demos.channels[i]],
                                     demos.channels[i])
        xyz = _xyz(demos, d.values)
        if xyz is not None:
            rec.log(f"/world/demos/{d.name}/path", rr.LineStrips3D([xyz], colors=[palette(k)], radii=UI(1.5),
                                                                   labels=[d.name], show_labels=False), static=True)
            rec.send_columns(f"/world/demos/{d.name}/now", indexes=[times],
                             columns=rr.Points3D.columns(positions=xyz, radii=np.full(len(xyz), UI(5.0))))
        if demos.kind == "skeleton":
            _skeleton(rec, demos, d, k)
    paths = [p for p in (_xyz(demos, d.values) for d in demos.demos) if p is not None]
    return blueprint(demos, plotkit.eye_on(np.concatenate(paths), up=(0.0, 1.0, 0.0) if camera else (0.0, 0.0, 1.0))
                     if paths else None)


def _skeleton(rec, demos: Demonstrations, d, k: int) -> None:
    pos = demos.positions(d)
    index = {j: i for i, j in enumerate(demos.joints)}
    bones = [(index[a], index[b]) for a, b in KINECT_BONES if a in index and b in index]
    hands = [index[j] for j in ("HandLeft", "HandRight") if j in index]
    for h in hands:
        rec.log(f"/world/demos/{d.name}/trail_{demos.joints[h]}",
                rr.LineStrips3D([pos[:, h]], colors=[palette(k)], radii=0.002), static=True)
    for f in range(d.n_samples):
        rec.set_time(TIMELINE, duration=float(d.time[f]))
        p = pos[f]
        rec.log(f"/world/demos/{d.name}/bones",
                rr.LineStrips3D([[p[a], p[b]] for a, b in bones], colors=[palette(k)], radii=0.008))
        st = d.tracking[f] if d.tracking is not None else np.full(len(p), 2)
        rec.log(f"/world/demos/{d.name}/joints",
                rr.Points3D(p, radii=0.015, colors=[STATE_COLORS[int(s)] for s in st],
                            labels=list(KINECT_JOINTS) if len(p) == len(KINECT_JOINTS) else None,
                            show_labels=False))


def blueprint(demos: Demonstrations, eye=None) -> rrb.Blueprint:
    unit = unit_of(demos.units)
    plots = rrb.Tabs(*[rrb.TimeSeriesView(origin=f"/plots/{d.name}", name=f"{d.name}: channels as recorded [{unit}]")
                       for d in demos.demos], name="channels")
    if demos.kind == "joint":
        return rrb.Blueprint(plots)
    if demos.kind == "skeleton":
        world = rrb.Tabs(*[rrb.Spatial3DView(origin="/world", contents=f"/world/demos/{d.name}/**", name=d.name)
                           for d in demos.demos], name="skeletons")
    else:
        world = rrb.Spatial3DView(origin="/world", name=f"demonstrated paths [{unit}]", eye_controls=eye)
    return rrb.Blueprint(rrb.Horizontal(world, plots, column_shares=[3, 2]))
