"""Stage ``dtw_align`` (paper section 3.2, eqs 19-23): every demo aligned to a reference with DTW.

The reference is the first demo (as in the paper), the medoid (the demo with the least total DTW cost
to the others) or the DTW barycenter average (DBA, started from the medoid). Each demo is put on the
reference's time base by its warping path: where several of its samples match one reference index,
their mean is taken (so the aligned demo has exactly one sample per reference index).
"""

from __future__ import annotations

import time

import numpy as np

from contract.context import jobs as n_jobs
from contract.errors import InputError
from kernels.dtw import dtw_path, warmup
from stages.dtw_align.align import dba, distance_matrix, medoid, project
from stages.schema import DtwAlignParams
from stages.types import Alignment, Demonstrations


def run(motions: Demonstrations, *, params: DtwAlignParams, robot: str | None = None, ctx=None):
    """``robot`` is read by the recording only (the joints' limits drawn beside the demos)."""
    demos = motions
    jobs = n_jobs(ctx)
    if len(demos.demos) < 1:
        raise InputError("dtw_align: no demonstrations to align")
    compile_s = warmup()
    t0 = time.perf_counter()
    raw = [np.asarray(d.values, dtype=np.float64) for d in demos.demos]
    if params.standardize:
        pooled = np.concatenate(raw)
        mu, sd = pooled.mean(axis=0), pooled.std(axis=0)
        sd = np.where(sd > 0, sd, 1.0)
        series = [(v - mu) / sd for v in raw]
    else:
        mu, sd = 0.0, 1.0
        series = raw
    band = params.band if params.band is not None else params.band_cells

    D = distance_matrix(series, band=band, jobs=jobs)
    k_ref = 0 if params.reference == "first" else medoid(D)
    history: list[float] = []
    metrics: dict = {}
    if params.reference == "dba":
        res = dba(series, series[k_ref], iterations=params.dba_iterations, tol=params.dba_tol, band=band,
                  checkpoint=params.checkpoint, jobs=jobs)
        ref = res.barycenter
        history = res.history
        metrics["dba"] = {"iterations": res.iterations, "converged": res.converged, "history": history}
    else:
        ref = series[k_ref]
    ref_time = np.asarray(demos.demos[k_ref].time, dtype=np.float64)

    paths, costs, aligned, warped = [], [], [], []
    for s, v, d in zip(series, raw, demos.demos):
        p, c = dtw_path(ref, s, band=band, checkpoint=params.checkpoint)
        paths.append(p)
        costs.append(c)
        aligned.append(project(len(ref), p, v))
        warped.append(project(len(ref), p, np.asarray(d.time)[:, None])[:, 0])
    ref_values = ref * sd + mu if params.reference == "dba" else raw[k_ref]
    out = Alignment(kind=demos.kind, channels=demos.channels, units=demos.units,
                    names=tuple(d.name for d in demos.demos), reference=params.reference,
                    reference_demo=demos.demos[k_ref].name, time=ref_time, ref_values=ref_values,
                    aligned=np.stack(aligned), warped_time=np.stack(warped), paths=tuple(paths),
                    costs=np.asarray(costs), distances=D, dba_history=tuple(history))
    metrics.update({
        "summary": {"reference": params.reference, "reference_demo": out.reference_demo, "demos": len(raw),
                    "reference_samples": int(len(ref)), "mean_cost": float(np.mean(costs)),
                    "max_cost": float(np.max(costs))},
        "costs": {n: float(c) for n, c in zip(out.names, costs)},
        "path_lengths": {n: int(len(p)) for n, p in zip(out.names, paths)},
        "kernel_compile_or_cache_load_s": round(compile_s, 4),
        "dtw_seconds": round(time.perf_counter() - t0, 4),
    })
    return {"alignment": out}, metrics
