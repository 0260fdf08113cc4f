"""``em = "sklearn"``: the GMM of ``gmm_gmr`` fitted by scikit-learn's ``GaussianMixture`` itself (the
default, k-means + the compiled EM, is ``kernels.mixture.fit_kmeans_em``)."""

from __future__ import annotations

import warnings

import numpy as np

from kernels.mixture import time_based_init


def fit_gmm(X: np.ndarray, K: int, *, reg: float, seed: int, init: str = "kmeans", max_iter: int = 200,
            tol: float = 1e-4):
    """scikit-learn ``GaussianMixture`` (full covariances) with k-means or time-based initialisation."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture

    kw = dict(init_params="kmeans")
    if init == "time":
        w, mu, prec = time_based_init(X, K, reg)
        # with all three given, the responsibilities of init_params only seed shapes that are then
        # overwritten: "random_from_data" spares a k-means run.
        kw = dict(weights_init=w, means_init=mu, precisions_init=prec, init_params="random_from_data")
    g = GaussianMixture(K, covariance_type="full", reg_covar=reg, random_state=seed, max_iter=max_iter,
                        tol=tol, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        g.fit(X)
    return g
