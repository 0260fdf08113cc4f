"""The dmp recording: the aligned demos, the reproduction and every generalisation, in 3-D (Cartesian)
and as time series of position (with the demos), velocity and acceleration in the channels' units; joint
channels with their position and speed limits and the samples beyond them marked, the joint that leaves its
limits most (else moves most) first; obstacles drawn where scenarios have them. The reproduction is a wide
white line under the scenarios' thin coloured ones, so a scenario equal to it still shows."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stages import plotkit
from stages.plotkit import UI, robots
from stages.types import Alignment, DmpResult
from stages.viewkit import palette, xyz_columns
from stages.viewkit import xyz as xyz_of

QTY = {"position": "", "velocity": "/s", "acceleration": "/s²"}



def record(rec: rr.RecordingStream, *, outputs, inputs, scenarios=(), robot=None, **_) -> rrb.Blueprint:
    res: DmpResult = outputs["dmp"]
    al: Alignment = inputs["alignment"]
    ch = res.channels
    cart = xyz_columns(ch) is not None
    limits = plotkit.channel_limits(robot, ch)
    speed = robots.rated_speeds(robot, "urdf", ch) if limits else {}  # the URDF's (playback checks the rated)
    series = {(q, c): [] for q in QTY for c in ch}
    for k, d in enumerate(al.aligned):
        times = rr.TimeColumn("time", duration=al.time)
        for c, name in enumerate(ch):
            path = f"/plots/position/{name}/a_demos/{al.names[k]}"  # entity order is drawing order: demos first
            rec.log(path, rr.SeriesLines(names=f"{al.names[k]} (aligned demo)", colors=[(110, 110, 110)], widths=1.0),
                    static=True)
            rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=d[:, c]))
            series["position", name].append((al.time, d[:, c]))

    def xyz(a):
        return xyz_of(ch, a)

    if cart:
        # paths taken from a Kinect skeleton ("<Joint>.x") are in camera space, y up; robot frames are z up
        camera = any("." in c for c in ch)
        rec.log("/world", rr.ViewCoordinates.LUF if camera else rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("/world/demos", rr.LineStrips3D([xyz(a) for a in al.aligned], radii=UI(1.0),
                                                colors=[(120, 120, 120)]), static=True)
    for k, r in enumerate(res.rollouts):
        color = (255, 255, 255) if k == 0 else palette(k)
        times = rr.TimeColumn("time", duration=r.time)
        for qty, arr in (("position", r.x), ("velocity", r.v), ("acceleration", r.a)):
            for c, name in enumerate(ch):
                path = f"/plots/{qty}/{name}/b{k:02d}_{r.name}"  # the reproduction under the scenarios
                rec.log(path, rr.SeriesLines(names=r.name, colors=[color], widths=4.0 if k == 0 else 1.5),
                        static=True)
                rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=arr[:, c]))
                series[qty, name].append((r.time, arr[:, c]))
                if qty == "position" and name in limits:
                    plotkit.beyond_marks(rec, f"{path}/beyond", r.time, arr[:, c], *limits[name], r.name)
                if qty == "velocity" and name in speed:
                    plotkit.beyond_marks(rec, f"{path}/beyond", r.time, arr[:, c], -speed[name], speed[name],
                                         r.name)
        if cart:
            p = xyz(r.x)
            rec.log(f"/world/rollouts/{r.name}", rr.LineStrips3D([p], radii=UI(2.0), colors=[color], labels=[r.name],
                                                                 show_labels=False),
                    static=True)
            rec.send_columns(f"/world/rollouts/{r.name}/now", indexes=[times],
                             columns=rr.Points3D.columns(positions=p, radii=np.full(len(p), UI(5.0))))
            rec.log(f"/world/rollouts/{r.name}/goal", rr.Points3D(xyz(r.goal[None, :]), radii=UI(5.0), colors=[color]),
                    static=True)
    for sc in scenarios:
        if sc.obstacle is None or not cart:
            continue
        o = sc.obstacle
        c3 = np.zeros(3)
        c3[:len(o.center)] = o.center
        if o.kind in ("point", "sphere"):
            half = [[max(o.radius or 0.0, 0.004)] * 3]
            rec.log(f"/world/obstacles/{sc.name}", rr.Ellipsoids3D(centers=[c3], half_sizes=half,
                                                                  colors=[(255, 80, 80, 120)], fill_mode="solid"),
                    static=True)
        else:
            s3 = np.zeros(3)
            s3[:len(o.size)] = o.size
            rec.log(f"/world/obstacles/{sc.name}", rr.Boxes3D(centers=[c3], sizes=[s3], colors=[(255, 80, 80, 120)],
                                                             fill_mode="solid"), static=True)
    t_end = max(float(r.time[-1]) for r in res.rollouts)
    for name in ch:
        if name in limits:
            plotkit.limit_lines(rec, f"/plots/position/{name}", 0.0, t_end, *limits[name], unit="rad")
        if name in speed:
            plotkit.limit_lines(rec, f"/plots/velocity/{name}", 0.0, t_end, -speed[name], speed[name], unit="rad/s",
                                what="URDF speed limit")
    order = plotkit.order_channels(ch, [r.x for r in res.rollouts], limits)
    units = dict(zip(ch, res.units))
    plots = rrb.Tabs(*[rrb.Vertical(*[plotkit.series_view(
        f"/plots/{q}/{ch[c]}", f"{ch[c]} {q} [{units[ch[c]]}{per}]", series[q, ch[c]]) for q, per in QTY.items()],
        name=ch[c]) for c in order])
    if cart:
        pts = np.concatenate([xyz(r.x) for r in res.rollouts] + [xyz(a) for a in al.aligned])
        eye = plotkit.eye_on(pts, up=(0.0, 1.0, 0.0) if camera else (0.0, 0.0, 1.0))
        return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="/world", name="reproduction and generalisations",
                                                              eye_controls=eye), plots))
    return rrb.Blueprint(plots)
