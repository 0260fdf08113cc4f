"""Stage ``gmm_gmr`` (paper eqs 28-37): a GMM over (time, channels) of the aligned demos, k-means
initialisation then EM (full covariances, ``reg_covar`` on the diagonals), and GMR at the reference's
time base: the synthesised mean trajectory and its covariance at every sample.

``time_reg`` puts a floor under each component's spread in time (``kernels.time_floor``: by
default the standard deviation of one of K equal time slices): without it EM shrinks components onto
DTW's repeated samples or onto one demo where the demos disagree (time standard deviations down to
sqrt(reg_covar) = 1 ms), and the GMR mean ripples between them. Measured on the 30 LASA shapes, K = 20,
reproduction against the aligned demos' mean: median 2.29 / worst 22.1 mm without the floor, 2.07 / 17.0
mm with it (the value 1.0 was picked after a scan of 0-1 on these shapes: 0.5 gives 1.54 / 21.0).

``em = "compiled"`` (default) runs k-means (``kernels.kmeans``, scikit-learn's algorithm without its
0.7 s import) for the initial partition and the compiled EM of ``kernels.em_compiled`` (the same updates
as scikit-learn's, checked in the tests, without its per-component Python loops); ``em = "sklearn"`` runs
``GaussianMixture`` itself."""

from __future__ import annotations

import numpy as np

from contract.errors import InputError
from kernels.gmr import gmr
from kernels.mixture import data_matrix, fit_kmeans_em
from kernels.time_floor import regularisation, time_floor
from stages.schema import GmmGmrParams
from stages.types import Alignment, BicSelection, GaussianMixtureModel, Trajectory


def run(alignment: Alignment, bic: BicSelection, *, params: GmmGmrParams, robot: str | None = None, ctx=None):
    """``robot`` is read by the recording only (the joints' limits drawn beside the GMR)."""
    al = alignment
    K = params.n_components or int(bic.chosen_k)
    X = data_matrix(al.time, al.aligned)
    if K > len(X):
        raise InputError(f"gmm_gmr: {K} components (params.gmm_gmr.n_components) need at least {K} samples; "
                         f"the aligned demos have {len(X)} ({al.aligned.shape[0]} demo(s) x {al.aligned.shape[1]})")
    reg = regularisation(al.time, K, X.shape[1], params.reg_covar, params.time_reg)
    if params.em == "compiled":
        g = fit_kmeans_em(X, K, reg=reg, seed=params.seed, max_iter=params.max_iter, tol=params.tol)
    else:  # the schema refuses time_reg > 0 here
        from stages.gmm_gmr.fit import fit_gmm

        g = fit_gmm(X, K, reg=params.reg_covar, seed=params.seed, init=params.init, max_iter=params.max_iter,
                    tol=params.tol)
    D = X.shape[1]
    mean, cov, h = gmr(g.weights_, g.means_, g.covariances_, al.time, [0], list(range(1, D)))
    target = al.aligned.mean(axis=0)
    err = np.sqrt(np.sum((mean - target) ** 2, axis=1))
    model = GaussianMixtureModel(priors=g.weights_, means=g.means_, covariances=g.covariances_,
                                 features=("time",) + tuple(al.channels))
    traj = Trajectory(time=al.time, mean=mean, cov=cov, channels=al.channels, units=al.units)
    metrics = {
        "summary": {"n_components": K, "from": "params" if params.n_components else "bic_select",
                    "rmse_to_demo_mean": float(np.sqrt(np.mean(err ** 2))), "max_error": float(err.max())},
        "em": {"time_floor_s": time_floor(al.time, K, params.time_reg), "iterations": int(g.n_iter_),
               "converged": bool(g.converged_), "lower_bound": float(g.lower_bound_),
               "mean_loglik": float(g.score(X))},
    }
    return {"gmm": model, "synthesis": traj}, metrics
