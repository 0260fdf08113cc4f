"""The gmm_gmr recording: the demos, the Gaussians (ellipses over time per channel, ellipsoids in 3-D
for Cartesian data), the GMR mean and its one- and two-sigma tube."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stages.types import Alignment, GaussianMixtureModel, Trajectory
from stages.viewkit import palette, xyz_columns


def _ellipse(mu2, cov2, k_sigma=1.0, n=48):
    w, V = np.linalg.eigh(cov2)
    a = np.linspace(0, 2 * np.pi, n)
    circle = np.stack([np.cos(a), np.sin(a)], axis=1)
    return mu2 + k_sigma * circle @ (V * np.sqrt(np.maximum(w, 0))).T


def record(rec: rr.RecordingStream, *, outputs, inputs, **_) -> rrb.Blueprint:
    g: GaussianMixtureModel = outputs["gmm"]
    tr: Trajectory = outputs["synthesis"]
    al: Alignment = inputs["alignment"]
    t = tr.time
    # per channel: demos, GMR mean and the 1- and 2-sigma tube as time series, and the (time, channel)
    # plane with the Gaussians as ellipses; time is scaled to the channel's range there so that the
    # plane is not a flat line (seconds against metres or radians).
    times = rr.TimeColumn("time", duration=t)
    for c, ch in enumerate(tr.channels):
        sd = np.sqrt(np.maximum(tr.cov[:, c, c], 0))
        series = [(f"demo_{k}", a[:, c], palette(k), 1.0) for k, a in enumerate(al.aligned)]
        series += [("gmr_mean", tr.mean[:, c], (255, 255, 255), 3.0)]
        for ks in (1, 2):
            series += [(f"plus_{ks}sigma", tr.mean[:, c] + ks * sd, (255, 255, 255), 1.0),
                       (f"minus_{ks}sigma", tr.mean[:, c] - ks * sd, (255, 255, 255), 1.0)]
        for name, v, color, width in series:
            path = f"/series/{ch}/{name}"
            rec.log(path, rr.SeriesLines(names=name, colors=[color], widths=width), static=True)
            rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=v))
        a_scale = float(np.ptp(al.aligned[:, :, c])) / max(float(np.ptp(t)), 1e-12) or 1.0
        base = f"/planes/{ch}"
        rec.log(f"{base}/demos", rr.LineStrips2D([np.c_[a_scale * t, -a[:, c]] for a in al.aligned],
                                                 colors=[palette(k) for k in range(len(al.aligned))],
                                                 radii=0.001 * float(np.ptp(al.aligned[:, :, c]) or 1.0)), static=True)
        rec.log(f"{base}/gmr_mean", rr.LineStrips2D([np.c_[a_scale * t, -tr.mean[:, c]]], colors=[(255, 255, 255)]),
                static=True)
        idx = [0, 1 + c]
        T = np.diag([a_scale, -1.0])
        ell = [_ellipse(T @ g.means[k, idx], T @ g.covariances[k][np.ix_(idx, idx)] @ T.T)
               for k in range(len(g.priors))]
        rec.log(f"{base}/gaussians", rr.LineStrips2D(ell, colors=[(255, 90, 90)]), static=True)
    cols = xyz_columns(tr.channels)
    if cols is not None:
        ix, iy, iz = cols

        def xyz(a):
            return np.c_[a[:, ix], a[:, iy], a[:, iz] if iz is not None else np.zeros(len(a))]

        # paths taken from a Kinect skeleton ("<Joint>.x") are in camera space, y up; robot frames are z up
        camera = any("." in c for c in tr.channels)
        rec.log("/world", rr.ViewCoordinates.LUF if camera else rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("/world/demos", rr.LineStrips3D([xyz(a) for a in al.aligned], radii=0.001,
                                                colors=[palette(k) for k in range(len(al.aligned))]), static=True)
        rec.log("/world/gmr_mean", rr.LineStrips3D([xyz(tr.mean)], radii=0.002, colors=[(255, 255, 255)]), static=True)
        sel = [1 + ix, 1 + iy] + ([1 + iz] if iz is not None else [])
        centers = g.means[:, sel]
        covs = g.covariances[:, sel][:, :, sel]
        if iz is None:
            centers = np.c_[centers, np.zeros(len(centers))]
            covs = np.stack([np.pad(c2, ((0, 1), (0, 1))) for c2 in covs])
        quats, halves = [], []
        for c3 in covs:
            w, V = np.linalg.eigh(c3)
            if np.linalg.det(V) < 0:
                V[:, 0] = -V[:, 0]
            from scipy.spatial.transform import Rotation

            quats.append(Rotation.from_matrix(V).as_quat())
            halves.append(np.sqrt(np.maximum(w, 1e-12)))
        rec.log("/world/gaussians", rr.Ellipsoids3D(centers=centers, half_sizes=halves, quaternions=quats,
                                                    colors=[(255, 90, 90, 90)], fill_mode="solid"), static=True)
        views = [rrb.Spatial3DView(origin="/world", name="demos, Gaussians, GMR mean")]
    else:
        views = []
    per_channel = rrb.Tabs(*[rrb.Vertical(
        rrb.TimeSeriesView(origin=f"/series/{ch}", name=f"{ch}: demos, GMR, tube"),
        rrb.Spatial2DView(origin=f"/planes/{ch}", name=f"{ch}: Gaussians (time scaled)"), name=ch)
        for ch in tr.channels])
    return rrb.Blueprint(rrb.Horizontal(*views, per_channel), collapse_panels=False)
