"""Stage ``bic_select``: BIC (paper eq 31) over K for a GMM of the aligned demos, and the chosen K.

Three curves come from the same fits, and ``rule`` says which one chooses:

- ``naive``: eq 31 as printed, ``BIC(K) = -2 L(K) + n_p(K) log(n)`` with every sample counted as
  independent. 7 demos x 1000 samples of smooth trajectories are not 7000 independent samples: the penalty
  is far too weak against the likelihood gain and the sweep runs to the top of the range (K = 30 on Sine).
- ``ess``: the same with the effective sample size ``n_eff = n / tau`` (tau the integrated
  autocorrelation time of the demos' residuals about their mean, Geyer's initial positive sequence):
  ``BIC_ess(K) = -2 (n_eff / n) L(K) + n_p(K) log(n_eff)``. It over-corrects: the residuals about the
  mean are slow, whole-demo deviations (tau = 100-300 samples on LASA), so n_eff is a few dozen and the
  choice falls to K = 3-7, whose GMR misses held-out demos by 12 % more than the best K does (median
  over the 30 LASA shapes; within 5 % on 6 of them).
- ``cv`` (default): the demonstrations, not the samples, are the independent units, so the correction
  is made on them: leave-one-demo-out cross-validation. For each K the GMM fitted to all demos is refitted
  (warm-started EM) without demo d, and the held-out demo's mean log-likelihood per sample is scored; the
  chosen K maximises its mean over the folds. It estimates the expected log-likelihood of a new
  demonstration directly, where the information criteria's penalties assume independent samples.
  Measured on all 30 LASA shapes: K = 3-27 (median 13) and the chosen K's held-out GMR error is within
  0.0-4.1 % of the best K's in 1..30 (``bench``; see the README).

Ties go to the smaller K. With a single demonstration there is no other demo to hold out, so ``cv``
holds out contiguous blocks of time instead (``rule_used = "cv_blocks"``): the demo is cut into
``blocks`` equal blocks, and fold f refits (warm-started EM) without the interior blocks b with
b mod 5 = f, then the GMR is scored on them; K minimises the held-out GMR RMSE over all folds. The first and
last blocks are always kept (the GMR would extrapolate there). The block length is the resolution the
test can see: detail shorter than a block is not rewarded. Measured on the three real single-demo
recordings in ``../shared/data`` (iiwa ``shake.txt``, Baxter ``greet.dat`` and ``Explore1JA.csv``) and on
the first demo of each of the 30 LASA shapes, with about ``block_samples`` = 300 fitted samples: 20 blocks
chose K = 30 / 7 / 11 (in-sample error 1.0 / 1.12 / 2.73x the best K's; LASA median 1.22x, worst 1.60x),
40 blocks (the default) K = 28 / 6 / 25 (1.12 / 1.11 / 1.12x; LASA median 1.0x, worst 1.49x). ESS-BIC,
the former fallback, picked K = 1 / 4 / 1 (17.8 / 1.04 / 5.5x).

Whatever the rule, when the chosen K reproduces the demos much worse than the best K in the range
(``warn_ratio``: held-out error with several demos, in-sample error with one) the stage says so in a
warning that ``lfd run`` prints and the recording shows.

The GMR reproduction error is reported two ways per K: in-sample (``gmr_rmse``: the GMR of the fit to
all demos against the demos' mean, which keeps falling with K) and held out (``cv_rmse``: the GMR of
each fold's fit against the demo it did not see, which flattens once the shape is captured and is the
quantity "within 5 % of the best K" is judged on).

The fits add ``reg_covar`` to the diagonals and, if ``time_reg`` > 0, the floor on each component's
spread in time that ``gmm_gmr`` applies (``kernels.time_floor``); by default K is chosen on the
plain GMM (with the floor the held-out likelihood keeps rising with K to the top of the range).

Speed: the fits use every k-th sample (about ``samples_per_demo`` per demo; the likelihood is scaled
back to all samples), a time-based initialisation (K equal time slices, next to the optimum on
trajectory data) and an EM vectorised over components (``kernels.em``).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from contract.context import jobs, track
from contract.errors import InputError
from kernels.em import em, mean_log_likelihood
from kernels.gmr import gmr
from kernels.mixture import bic, data_matrix, fit_time_em, integrated_autocorrelation_time
from kernels.time_floor import regularisation
from stages.schema import BicSelectParams
from stages.types import Alignment, BicSelection


def held_out(time, aligned, stride, fit, *, reg):
    """Leave-one-demo-out scores of a GMM fit ``(w, mu, S)`` to all demos: per fold, EM warm-started
    from it on the other demos, then the held-out demo's mean log-likelihood per sample and its GMR
    RMSE, both at the fit's stride. Returns two arrays of shape (n_demos,)."""
    n_demos, _, C = aligned.shape
    out_idx = list(range(1, C + 1))
    ts = np.asarray(time)[::stride]
    ll, sq = np.empty(n_demos), np.empty(n_demos)
    for d in range(n_demos):
        rest = data_matrix(time, np.delete(aligned, d, axis=0), stride)
        w, mu, S, _ = em(rest, *fit, reg=reg)
        x = aligned[d, ::stride]
        m, _, _ = gmr(w, mu, S, ts, [0], out_idx)
        ll[d] = mean_log_likelihood(np.c_[ts, x], w, mu, S)
        sq[d] = np.mean(np.sum((m - x) ** 2, axis=1))
    return ll, np.sqrt(sq)


def held_out_blocks(time, x, stride, fit, *, reg, n_blocks, n_folds=5):
    """Blocked cross-validation of one demo ``x`` (n, C) for a GMM fit ``(w, mu, S)`` at the fit's stride:
    per fold, EM warm-started from the fit without the interior blocks b with b mod n_folds = fold, then
    the held-out samples' mean log-likelihood and squared GMR error. Returns (mean log-likelihood per fold,
    pooled RMSE over all held-out samples)."""
    ts, xs = np.asarray(time)[::stride], x[::stride]
    X = np.c_[ts, xs]
    D = X.shape[1]
    block = np.minimum((np.arange(len(ts)) * n_blocks) // len(ts), n_blocks - 1)
    ll, sq, n = [], 0.0, 0
    for f in range(n_folds):
        held = np.isin(block, [b for b in range(1, n_blocks - 1) if b % n_folds == f])
        if not held.any():
            continue
        w, mu, S, _ = em(X[~held], *fit, reg=reg)
        m, _, _ = gmr(w, mu, S, ts[held], [0], list(range(1, D)))
        ll.append(mean_log_likelihood(X[held], w, mu, S))
        sq += float(np.sum((m - xs[held]) ** 2))
        n += int(held.sum())
    return np.asarray(ll), float(np.sqrt(sq / max(n, 1)))


def run(alignment: Alignment, *, params: BicSelectParams, ctx=None):
    al = alignment
    n_demos, L, C = al.aligned.shape
    X = data_matrix(al.time, al.aligned)
    n, D = X.shape
    stride = max(1, L // params.samples_per_demo)
    Xs = data_matrix(al.time, al.aligned, stride)
    mean = al.aligned.mean(axis=0)
    tau = integrated_autocorrelation_time(al.aligned - mean) if n_demos > 1 else \
        integrated_autocorrelation_time(np.diff(al.aligned, axis=1))
    n_eff = max(n / tau, 2.0)
    rule_used = params.rule if (params.rule != "cv" or n_demos > 1) else "cv_blocks"
    cv, blocks = rule_used == "cv", rule_used == "cv_blocks"
    if blocks:  # one demo: more samples, so that every held-out block keeps a dozen or more
        stride = max(1, L // params.block_samples)
        Xs = data_matrix(al.time, al.aligned, stride)
    fold_size = len(Xs) - len(Xs) // n_demos if cv else (len(Xs) * 3) // 4
    ks = [K for K in range(params.k_min, params.k_max + 1) if K <= len(Xs) and not ((cv or blocks) and K > fold_size)]
    if not ks:
        raise InputError(f"bic_select: the aligned demos have {len(Xs)} fitted samples, fewer than k_min = "
                         f"{params.k_min} components (params.bic_select.k_min)")

    def score(K):
        reg = regularisation(al.time, K, D, params.reg_covar, params.time_reg)
        w, mu, S, hist = fit_time_em(Xs, K, reg=reg)
        loglik = hist[-1] * n  # mean log-likelihood per sample, scaled to all samples
        m, _, _ = gmr(w, mu, S, al.time, [0], list(range(1, D)))
        r = {"ll": loglik, "naive": bic(loglik, K, D, n), "ess": bic(loglik * n_eff / n, K, D, n_eff),
             "err": float(np.sqrt(np.mean(np.sum((m - mean) ** 2, axis=1))))}
        if cv:
            f_ll, f_err = held_out(al.time, al.aligned, stride, (w, mu, S), reg=reg)
            r.update(cv_ll=float(f_ll.mean()), cv_se=float(f_ll.std(ddof=1) / np.sqrt(n_demos)),
                     cv_err=float(np.sqrt(np.mean(f_err ** 2))))
        elif blocks:
            f_ll, f_err = held_out_blocks(al.time, al.aligned[0], stride, (w, mu, S), reg=reg,
                                          n_blocks=params.blocks)
            se = float(f_ll.std(ddof=1) / np.sqrt(len(f_ll))) if len(f_ll) > 1 else 0.0
            r.update(cv_ll=float(f_ll.mean()), cv_se=se, cv_err=f_err)
        return r

    # The K are independent and the compiled EM releases the GIL: as many threads as ``--jobs`` allows.
    with ThreadPoolExecutor(min(len(ks), jobs(ctx))) as pool:
        rows = list(track(ctx, pool.map(score, ks), "BIC sweep", total=len(ks)))
    col = {k: [r[k] for r in rows] for k in rows[0]}
    naive, ess, ll, err = col["naive"], col["ess"], col["ll"], col["err"]
    cv_ll, cv_se, cv_err = col.get("cv_ll", []), col.get("cv_se", []), col.get("cv_err", [])
    curve = {"naive": np.asarray(naive), "ess": np.asarray(ess), "cv": -np.asarray(cv_ll),
             "cv_blocks": np.asarray(cv_err)}[rule_used]
    chosen = int(ks[int(np.argmin(curve))])
    held = cv or blocks
    i = ks.index(chosen)
    best = int(ks[int(np.argmin(err))])
    metrics = {
        "summary": {"chosen_k": chosen, "rule": params.rule, "rule_used": rule_used,
                    "naive_k": int(ks[int(np.argmin(naive))]), "ess_k": int(ks[int(np.argmin(ess))]),
                    "cv_k": int(ks[int(np.argmax(cv_ll))]) if cv else None, "n": int(n),
                    "n_effective": round(n_eff, 1), "tau": round(tau, 2), "stride": stride},
        "gmr_rmse_at_chosen_k": err[i],
        "best_gmr_rmse": {"k": best, "rmse": min(err)},
        "chosen_over_best_rmse": err[i] / max(min(err), 1e-300),
    }
    if held:
        best_cv = int(ks[int(np.argmin(cv_err))])
        metrics["held_out"] = {
            "folds": "demos" if cv else f"{params.blocks} time blocks",
            "rmse_at_chosen_k": cv_err[i], "best": {"k": best_cv, "rmse": min(cv_err)},
            "chosen_over_best_rmse": cv_err[i] / max(min(cv_err), 1e-300),
            "ess_k_over_best_rmse": cv_err[ks.index(metrics["summary"]["ess_k"])] / max(min(cv_err), 1e-300),
        }
    # With several demos the held-out error is the one that means something (in-sample keeps falling with
    # K); with one demo the held-out blocks chose K, so the in-sample error says what that choice costs.
    judged = "held_out" if cv else "in_sample"
    ratio = metrics["held_out"]["chosen_over_best_rmse"] if cv else metrics["chosen_over_best_rmse"]
    best_k = metrics["held_out"]["best"]["k"] if cv else best
    metrics["chosen_over_best"] = {"error": judged, "ratio": ratio, "best_k": best_k}
    warnings = []
    if rule_used != params.rule:
        warnings.append(f"one demonstration: K chosen by held-out time blocks ({rule_used}), not by "
                        f"leave-one-demo-out")
    if ratio > params.warn_ratio:
        what = "the held-out demos" if cv else "the demo (in sample)"
        warnings.append(f"chosen K = {chosen} ({rule_used}) reproduces {what} {ratio:.1f}x worse than K = {best_k} "
                        f"does (warn_ratio {params.warn_ratio:g}); params.gmm_gmr.n_components overrides it")
    metrics["warnings"] = warnings
    nan = np.full(len(ks), np.nan)
    out = BicSelection(ks=np.asarray(ks), bic_naive=np.asarray(naive), bic_ess=np.asarray(ess),
                       loglik=np.asarray(ll), gmr_rmse=np.asarray(err),
                       cv_loglik=np.asarray(cv_ll) if held else nan, cv_loglik_se=np.asarray(cv_se) if held else nan,
                       cv_rmse=np.asarray(cv_err) if held else nan, chosen_k=chosen, rule=params.rule,
                       rule_used=rule_used, n_samples=int(n), n_effective=float(n_eff), tau=float(tau),
                       warnings=tuple(warnings))
    return {"bic": out}, metrics
