"""The bic_select recording: the BIC curves (naive, effective sample size) and the held-out
log-likelihood over K, the choice marked on the curve of the rule that made it, and the GMR error over K
(in-sample against the demos' mean, and on held-out demos)."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stages.types import BicSelection
from stages.viewkit import scaled_unit

CURVES = {  # entity: legend, color, view title
    "naive": ("BIC, every sample independent", (200, 120, 60), "BIC, naive"),
    "ess": ("BIC, n_eff = {n_eff:.0f}", (80, 160, 255), "BIC with n_eff"),
    "cv": ("held-out log-likelihood per sample ({folds})", (230, 200, 80), "held-out log-likelihood"),
}
FOLDS = {"cv": "leave one demo out", "cv_blocks": "held-out time blocks"}


def record(rec: rr.RecordingStream, *, outputs, inputs, **_) -> rrb.Blueprint:
    b: BicSelection = outputs["bic"]
    factor, unit = scaled_unit(inputs["alignment"].units)
    ks = rr.TimeColumn("K", sequence=b.ks)
    has_cv = bool(np.isfinite(b.cv_loglik).all()) and len(b.cv_loglik) > 0 and b.rule_used in FOLDS
    values = {"naive": b.bic_naive, "ess": b.bic_ess, "cv": b.cv_loglik}
    names = ["ess", "naive"] + (["cv"] if has_cv else [])
    for name in names:
        label, color, _ = CURVES[name]
        rec.log(f"/bic/{name}", rr.SeriesLines(names=label.format(n_eff=b.n_effective,
                                                                  folds=FOLDS.get(b.rule_used, "")),
                                               colors=[color]), static=True)
        rec.send_columns(f"/bic/{name}", indexes=[ks], columns=rr.Scalars.columns(scalars=values[name]))
    if has_cv:  # one standard error band of the folds' mean
        for side, sign in (("upper", 1.0), ("lower", -1.0)):
            rec.log(f"/bic/cv_se/{side}", rr.SeriesLines(names=f"+-1 s.e. ({side})", colors=[(150, 130, 60)]),
                    static=True)
            rec.send_columns(f"/bic/cv_se/{side}", indexes=[ks],
                             columns=rr.Scalars.columns(scalars=b.cv_loglik + sign * b.cv_loglik_se))
    i = list(b.ks).index(b.chosen_k)
    rec.set_time("K", sequence=int(b.chosen_k))
    # cv_blocks chooses on the held-out GMR error: the mark goes on that curve.
    chosen_path = "/gmr_rmse/chosen" if b.rule_used == "cv_blocks" else "/bic/chosen"
    chosen_value = b.cv_rmse[i] * factor if b.rule_used == "cv_blocks" else values[b.rule_used][i]
    # The label says when the rule fell back and what the choice costs against the best K (the stage's
    # warnings, shown in full in the recording's warnings panel).
    fell_back = f", fell back from {b.rule}" if b.rule_used != b.rule else ""
    err = b.cv_rmse if has_cv or b.rule_used == "cv_blocks" else b.gmr_rmse
    cost = ""
    if np.isfinite(err).any() and np.nanmin(err) > 0:
        best = int(np.nanargmin(err))
        if best != i:
            cost = f"; error {err[i] / err[best]:.1f}x that of K = {b.ks[best]}"
    rec.log(chosen_path, rr.SeriesPoints(names=f"chosen K = {b.chosen_k} ({b.rule_used}{fell_back}{cost})",
                                         colors=[(255, 255, 255)], marker_sizes=8.0))
    rec.log(chosen_path, rr.Scalars(float(chosen_value)))
    rec.log("/gmr_rmse/in_sample", rr.SeriesLines(names=f"GMR RMSE to the demos' mean (in sample) [{unit}]",
                                                  colors=[(120, 220, 120)]), static=True)
    rec.send_columns("/gmr_rmse/in_sample", indexes=[ks], columns=rr.Scalars.columns(scalars=b.gmr_rmse * factor))
    if has_cv:
        rec.log("/gmr_rmse/held_out", rr.SeriesLines(names=f"GMR RMSE, held out ({FOLDS[b.rule_used]}) [{unit}]",
                                                     colors=[(230, 200, 80)]), static=True)
        rec.send_columns("/gmr_rmse/held_out", indexes=[ks], columns=rr.Scalars.columns(scalars=b.cv_rmse * factor))
    # The curves differ by orders of magnitude: one view each, the choice marked on its own curve.
    views = []
    for name in names:
        contents = [f"/bic/{name}"] + (["/bic/cv_se/**"] if name == "cv" else []) + \
            (["/bic/chosen"] if name == b.rule_used else [])
        views.append(rrb.TimeSeriesView(origin="/bic", contents=contents, name=CURVES[name][2]))
    bottom = [rrb.TimeSeriesView(origin="/gmr_rmse", name=f"GMR reproduction error [{unit}] over K")]
    return rrb.Blueprint(rrb.Vertical(rrb.Horizontal(*views), rrb.Horizontal(*bottom)))
