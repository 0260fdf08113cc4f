"""The gmm_gmr recording: the aligned demos, the Gaussians (ellipses over time per channel, ellipsoids in
3-D for Cartesian data), the GMR mean and its one- and two-sigma tube, in the channels' units; joint
channels with their position limits, the joint that leaves them most (else moves most) first."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stages import plotkit
from stages.plotkit import UI
from stages.types import Alignment, GaussianMixtureModel, Trajectory
from stages.viewkit import palette, xyz_columns


def _ellipse(mu2, cov2, k_sigma=1.0, n=48):
    w, V = np.linalg.eigh(cov2)
    a = np.linspace(0, 2 * np.pi, n)
    circle = np.stack([np.cos(a), np.sin(a)], axis=1)
    return mu2 + k_sigma * circle @ (V * np.sqrt(np.maximum(w, 0))).T


def record(rec: rr.RecordingStream, *, outputs, inputs, robot=None, **_) -> rrb.Blueprint:
    g: GaussianMixtureModel = outputs["gmm"]
    tr: Trajectory = outputs["synthesis"]
    al: Alignment = inputs["alignment"]
    t = tr.time
    # per channel: demos, GMR mean and the 1- and 2-sigma tube as time series, and the (time, channel)
    # plane with the Gaussians as ellipses; time is scaled to the channel's range there so that the
    # plane is not a flat line (seconds against metres or radians).
    times = rr.TimeColumn("time", duration=t)
    units = dict(zip(tr.channels, tr.units))
    limits = plotkit.channel_limits(robot, tr.channels)
    drawn, scales = {}, {}
    for c, ch in enumerate(tr.channels):
        sd = np.sqrt(np.maximum(tr.cov[:, c, c], 0))
        series = [(f"a_demo_{k}", f"{al.names[k]} (aligned demo)", a[:, c], palette(k), 1.0)
                  for k, a in enumerate(al.aligned)]
        series += [("b_gmr_mean", "GMR mean", tr.mean[:, c], (255, 255, 255), 3.0)]
        for ks in (1, 2):
            series += [(f"c_plus_{ks}sigma", f"+{ks} sigma", tr.mean[:, c] + ks * sd, (255, 255, 255), 1.0),
                       (f"c_minus_{ks}sigma", f"-{ks} sigma", tr.mean[:, c] - ks * sd, (255, 255, 255), 1.0)]
        for key, name, v, color, width in series:
            path = f"/series/{ch}/{key}"
            rec.log(path, rr.SeriesLines(names=name, colors=[color], widths=width), static=True)
            rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=v))
        drawn[ch] = [(t, v) for _, _, v, _, _ in series]
        if ch in limits:
            plotkit.limit_lines(rec, f"/series/{ch}", float(t[0]), float(t[-1]), *limits[ch])
            plotkit.beyond_marks(rec, f"/series/{ch}/b_gmr_mean/beyond", t, tr.mean[:, c], *limits[ch], "GMR mean")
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
        scales[ch] = a_scale
    cols = xyz_columns(tr.channels)
    if cols is not None:
        ix, iy, iz = cols

        def xyz(a):
            return np.c_[a[:, ix], a[:, iy], a[:, iz] if iz is not None else np.zeros(len(a))]

        # paths taken from a Kinect skeleton ("<Joint>.x") are in camera space, y up; robot frames are z up
        camera = any("." in c for c in tr.channels)
        rec.log("/world", rr.ViewCoordinates.LUF if camera else rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("/world/demos", rr.LineStrips3D([xyz(a) for a in al.aligned], radii=UI(1.0),
                                                colors=[palette(k) for k in range(len(al.aligned))]), static=True)
        rec.log("/world/gmr_mean", rr.LineStrips3D([xyz(tr.mean)], radii=UI(2.5), colors=[(255, 255, 255)]),
                static=True)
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
        eye = plotkit.eye_on(np.concatenate([xyz(a) for a in al.aligned]),
                             up=(0.0, 1.0, 0.0) if camera else (0.0, 0.0, 1.0))
        views = [rrb.Spatial3DView(origin="/world", name="aligned demos, Gaussians (1 sigma), GMR mean",
                                   eye_controls=eye)]
    else:
        views = []
    order = [tr.channels[c] for c in plotkit.order_channels(tr.channels, [tr.mean, *al.aligned], limits)]
    per_channel = rrb.Tabs(*[rrb.Vertical(
        plotkit.series_view(f"/series/{ch}", f"{ch} [{units[ch]}]: aligned demos, GMR mean, 1 and 2 sigma", drawn[ch]),
        rrb.Spatial2DView(origin=f"/planes/{ch}", name=f"{ch}: the {len(g.priors)} Gaussians in (time, {ch}): "
                          f"right = time, 1 s drawn as {scales[ch]:.3g} {units[ch]}; up = {ch} [{units[ch]}]"),
        name=ch) for ch in order])
    return rrb.Blueprint(rrb.Horizontal(*views, per_channel))
