"""The dmp recording: the aligned demos, the reproduction and every generalisation, in 3-D (Cartesian)
and as time series of position, velocity and acceleration; obstacles drawn where scenarios have them."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stages.types import Alignment, DmpResult
from stages.viewkit import palette, xyz_columns
from stages.viewkit import xyz as xyz_of


def record(rec: rr.RecordingStream, *, outputs, inputs, scenarios=(), **_) -> rrb.Blueprint:
    res: DmpResult = outputs["dmp"]
    al: Alignment = inputs["alignment"]
    ch = res.channels
    cart = xyz_columns(ch) is not None

    def xyz(a):
        return xyz_of(ch, a)

    if cart:
        # paths taken from a Kinect skeleton ("<Joint>.x") are in camera space, y up; robot frames are z up
        camera = any("." in c for c in ch)
        rec.log("/world", rr.ViewCoordinates.LUF if camera else rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("/world/demos", rr.LineStrips3D([xyz(a) for a in al.aligned], radii=0.0008,
                                                colors=[(120, 120, 120)]), static=True)
    for k, r in enumerate(res.rollouts):
        color = (255, 255, 255) if k == 0 else palette(k)
        times = rr.TimeColumn("time", duration=r.time)
        for qty, arr in (("position", r.x), ("velocity", r.v), ("acceleration", r.a)):
            for c, name in enumerate(ch):
                path = f"/plots/{qty}/{name}/{r.name}"
                rec.log(path, rr.SeriesLines(names=r.name, colors=[color]), static=True)
                rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=arr[:, c]))
        if cart:
            p = xyz(r.x)
            rec.log(f"/world/rollouts/{r.name}", rr.LineStrips3D([p], radii=0.002, colors=[color], labels=[r.name]),
                    static=True)
            rec.send_columns(f"/world/rollouts/{r.name}/now", indexes=[times],
                             columns=rr.Points3D.columns(positions=p, radii=[0.006] * len(p)))
            rec.log(f"/world/rollouts/{r.name}/goal", rr.Points3D(xyz(r.goal[None, :]), radii=0.006, colors=[color]),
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
    plots = rrb.Tabs(*[rrb.Vertical(*[rrb.TimeSeriesView(origin=f"/plots/{q}/{name}", name=f"{name} {q}")
                                      for q in ("position", "velocity", "acceleration")], name=name) for name in ch])
    if cart:
        return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="/world", name="reproduction and generalisations"),
                                            plots), collapse_panels=False)
    return rrb.Blueprint(plots, collapse_panels=False)
