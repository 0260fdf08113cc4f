"""The dtw_align recording: per demo the accumulated-cost matrix with its warping path drawn over it, raw
against aligned curves per channel in the channels' units (joint channels with their limits; the channel
that leaves them most, else moves most, first), the pairwise distance matrix, and DBA's convergence.

The cost matrices are what makes the file big: each is drawn from the series decimated to at most
``MAX_IMAGE`` samples and stored as 16-bit depth (log10 of the cost quantised over its range: the colour is
what a user reads, not the value), 0.3 MB a demo where float32 at 600 samples was 1.4 MB."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from kernels.dtw import accumulated_cost_matrix
from stages import plotkit
from stages.types import Alignment, Demonstrations
from stages.viewkit import palette

TIMELINE = "time"
MAX_IMAGE = 400  # the cost matrix is drawn from series decimated to at most this many samples
MAX_CHANNEL_VIEWS = 8


def _decimate(n: int) -> int:
    return max(1, int(np.ceil(n / MAX_IMAGE)))


def record(rec: rr.RecordingStream, *, outputs, inputs, params=None, robot=None, **_) -> rrb.Blueprint:
    al: Alignment = outputs["alignment"]
    demos: Demonstrations = inputs["motions"]
    ref = al.ref_values
    sr = _decimate(len(ref))
    for k, d in enumerate(demos.demos):
        sd = _decimate(d.n_samples)
        # The matrix of the decimated series is what the eye needs (the full one can be 20000^2);
        # log scale, since costs grow by orders of magnitude away from the path.
        D = accumulated_cost_matrix(ref[::sr], d.values[::sd], band=None)
        scale = float(np.median(np.diff(D[:, 0]))) if len(D) > 1 else 1.0
        img = np.log10(D + max(scale, 1e-12) * 1e-3)
        lo, span = float(img.min()), max(float(np.ptp(img)), 1e-12)
        q = np.round((img - lo) / span * 65535).astype(np.uint16)
        rec.log(f"/dtw/{d.name}/cost", rr.DepthImage(q, meter=65535 / span, colormap="viridis",
                                                     depth_range=[0.0, 65535.0]), static=True)
        p = al.paths[k]
        rec.log(f"/dtw/{d.name}/path", rr.LineStrips2D([np.c_[p[:, 1] / sd, p[:, 0] / sr]], colors=[(255, 80, 80)],
                                                        radii=0.6, labels=[f"{d.name}: cost {al.costs[k]:.4g}"]),
                static=True)
    limits = plotkit.channel_limits(robot, al.channels)
    order = plotkit.order_channels(al.channels, [d.values for d in demos.demos], limits)[:MAX_CHANNEL_VIEWS]
    drawn = {}
    for i in order:
        ch = al.channels[i]
        for k, d in enumerate(demos.demos):
            for kind, t, v in (("raw", d.time, d.values[:, i]), ("aligned", al.time, al.aligned[k, :, i])):
                path = f"/plots/{kind}/{ch}/{d.name}"
                rec.log(path, rr.SeriesLines(names=d.name, colors=[palette(k)]), static=True)
                rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                                 columns=rr.Scalars.columns(scalars=v))
                drawn.setdefault((kind, ch), []).append((t, v))
                if ch in limits:
                    plotkit.beyond_marks(rec, f"{path}/beyond", t, v, *limits[ch], d.name)
        for kind, t in (("raw", max((d.time for d in demos.demos), key=lambda x: x[-1])), ("aligned", al.time)):
            if ch in limits:
                plotkit.limit_lines(rec, f"/plots/{kind}/{ch}", float(t[0]), float(t[-1]), *limits[ch])
        path = f"/plots/aligned/{ch}/reference"
        rec.log(path, rr.SeriesLines(names=f"reference ({al.reference})", colors=[(255, 255, 255)], widths=3.0),
                static=True)
        rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=al.time)],
                         columns=rr.Scalars.columns(scalars=al.ref_values[:, i]))
    rec.log("/dtw/distance_matrix", rr.Tensor(al.distances, dim_names=["demo", "demo"]), static=True)
    rec.log("/dtw/demo_names", rr.TextDocument("\n".join(f"{k}: {n}" for k, n in enumerate(al.names))),
            static=True)
    for it, c in enumerate(al.dba_history):
        rec.set_time("dba_iteration", sequence=it)
        rec.log("/plots/dba/summed_cost", rr.Scalars(c))
    return blueprint(al, [al.channels[i] for i in order], drawn)


def blueprint(al: Alignment, channels_shown, drawn) -> rrb.Blueprint:
    units = dict(zip(al.channels, al.units))
    ref_name = f"the reference ({al.reference}: {al.reference_demo})"
    costs = rrb.Tabs(*[rrb.Spatial2DView(origin=f"/dtw/{n}",
                                         name=f"{n}: accumulated cost (log), down = {ref_name} time, "
                                              f"right = {n} time; red = warping path")
                       for n in al.names], name="cost")
    channels = rrb.Tabs(*[
        rrb.Vertical(plotkit.series_view(f"/plots/raw/{ch}", f"{ch} as recorded [{units[ch]}]", drawn["raw", ch]),
                     plotkit.series_view(f"/plots/aligned/{ch}", f"{ch} aligned to {ref_name} [{units[ch]}]",
                                         drawn["aligned", ch]), name=ch)
        for ch in channels_shown], name="channels")
    side = [rrb.TensorView(origin="/dtw/distance_matrix", name="pairwise DTW cost"),
            rrb.TextDocumentView(origin="/dtw/demo_names", name="demos")]
    if al.dba_history:
        side.append(rrb.TimeSeriesView(origin="/plots/dba", name="DBA summed cost"))
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(costs, rrb.Horizontal(*side), row_shares=[3, 1]), channels,
                                        column_shares=[1, 1]))
