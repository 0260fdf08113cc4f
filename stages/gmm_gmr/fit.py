"""Fitting the GMM of ``gmm_gmr`` with scikit-learn: its ``KMeans`` partition as the initial guess
for the compiled EM of ``kernels.em`` (the paper's k-means + EM), or ``GaussianMixture`` itself."""

from __future__ import annotations

import warnings

import numpy as np

from kernels.em import reg_vector
from kernels.mixture import FittedGMM, time_based_init


def kmeans_init(X: np.ndarray, K: int, reg: float, seed: int):
    """Hard k-means partition (scikit-learn ``KMeans``, as ``GaussianMixture(init_params="kmeans")``
    does) turned into priors, means and covariances."""
    from sklearn.cluster import KMeans

    labels = KMeans(K, n_init=1, random_state=seed).fit(X).labels_
    D = X.shape[1]
    w, mu, S = np.zeros(K), np.zeros((K, D)), np.zeros((K, D, D))
    for k in range(K):
        sel = X[labels == k]
        w[k] = len(sel) / len(X)
        mu[k] = sel.mean(axis=0)
        d = sel - mu[k]
        S[k] = d.T @ d / max(len(sel), 1) + np.diag(reg_vector(reg, D))
    return w, mu, S


def fit_kmeans_em(X: np.ndarray, K: int, *, reg: float, seed: int, max_iter: int = 300, tol: float = 1e-6):
    """The paper's GMM: k-means initialisation, then EM (the compiled loop, equal to scikit-learn's
    updates; ``tol`` on the mean log-likelihood per sample)."""
    from kernels.em import em

    w, mu, S = kmeans_init(X, K, reg, seed)
    w, mu, S, hist = em(X, w, mu, S, reg=reg, max_iter=max_iter, tol=tol)
    return FittedGMM(w, mu, S, hist, max_iter)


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
