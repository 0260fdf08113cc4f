"""The dtw_align recording: per demo the accumulated-cost matrix with its warping path drawn over it, raw
against aligned curves per channel, the pairwise distance matrix, and DBA's convergence."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from kernels.dtw import accumulated_cost_matrix
from stages.types import Alignment, Demonstrations
from stages.viewkit import palette

TIMELINE = "time"
MAX_IMAGE = 600  # the cost matrix is drawn from series decimated to at most this many samples
MAX_CHANNEL_VIEWS = 8


def _decimate(n: int) -> int:
    return max(1, int(np.ceil(n / MAX_IMAGE)))


def record(rec: rr.RecordingStream, *, outputs, inputs, params=None, **_) -> rrb.Blueprint:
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
        img = np.log10(D + max(scale, 1e-12) * 1e-3).astype(np.float32)
        rec.log(f"/dtw/{d.name}/cost", rr.DepthImage(img, meter=1.0, colormap="viridis",
                                                     depth_range=[float(img.min()), float(img.max())]),
                static=True)
        p = al.paths[k]
        rec.log(f"/dtw/{d.name}/path", rr.LineStrips2D([np.c_[p[:, 1] / sd, p[:, 0] / sr]], colors=[(255, 80, 80)],
                                                        radii=0.6, labels=[f"{d.name}: cost {al.costs[k]:.4g}"]),
                static=True)
    plotted = range(min(len(al.channels), MAX_CHANNEL_VIEWS))
    for i in plotted:
        ch = al.channels[i]
        for k, d in enumerate(demos.demos):
            for kind, t, v in (("raw", d.time, d.values[:, i]), ("aligned", al.time, al.aligned[k, :, i])):
                path = f"/plots/{kind}/{ch}/{d.name}"
                rec.log(path, rr.SeriesLines(names=d.name, colors=[palette(k)]), static=True)
                rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                                 columns=rr.Scalars.columns(scalars=v))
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
    return blueprint(al)


def blueprint(al: Alignment) -> rrb.Blueprint:
    costs = rrb.Tabs(*[rrb.Spatial2DView(origin=f"/dtw/{n}", name=f"cost {n}") for n in al.names], name="cost")
    channels = rrb.Tabs(*[
        rrb.Vertical(rrb.TimeSeriesView(origin=f"/plots/raw/{ch}", name=f"{ch} raw"),
                     rrb.TimeSeriesView(origin=f"/plots/aligned/{ch}", name=f"{ch} aligned"), name=ch)
        for ch in al.channels[:MAX_CHANNEL_VIEWS]], name="channels")
    side = [rrb.TensorView(origin="/dtw/distance_matrix", name="pairwise DTW cost"),
            rrb.TextDocumentView(origin="/dtw/demo_names", name="demos")]
    if al.dba_history:
        side.append(rrb.TimeSeriesView(origin="/plots/dba", name="DBA summed cost"))
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(costs, rrb.Horizontal(*side), row_shares=[3, 1]), channels,
                                        column_shares=[1, 1]), collapse_panels=False)
