"""Expectation-maximisation for a full-covariance GMM, vectorised over components (numpy).

scikit-learn's ``GaussianMixture`` loops over components in Python in every E and M step; for the
K = 1..30 sweep of ``bic_select`` on trajectory data that overhead dominates. This EM computes the
same updates (responsibilities in the log domain by log-sum-exp; ``reg`` added to every covariance
diagonal, as scikit-learn's ``reg_covar``; here also one value per feature) for all components at once.
"""

from __future__ import annotations

import numpy as np


def log_prob(X, weights, means, covs):
    """log(pi_k N(x_n; mu_k, Sigma_k)) of shape (K, N), through the inverse Cholesky factors (batched
    matrix products rather than per-component solves)."""
    K, D = means.shape
    L = np.linalg.cholesky(covs)
    Linv = np.linalg.inv(L)
    diff = X[None, :, :] - means[:, None, :]  # (K, N, D)
    y = diff @ np.swapaxes(Linv, 1, 2)  # rows of L^-1 (x - mu)
    maha = np.sum(y * y, axis=2)
    logdet = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
    return np.log(weights)[:, None] - 0.5 * (maha + logdet[:, None] + D * np.log(2.0 * np.pi))


def logsumexp0(a):
    """log(sum(exp(a), axis=0)), shifted by the maximum so nothing overflows or underflows to 0/0."""
    m = a.max(axis=0)
    return m + np.log(np.exp(a - m[None, :]).sum(axis=0))


def mean_log_likelihood(X, weights, means, covs) -> float:
    return float(logsumexp0(log_prob(X, weights, means, covs)).mean())


def reg_vector(reg, D: int) -> np.ndarray:
    """A scalar or per-feature regularisation as a (D,) array."""
    return np.ascontiguousarray(np.broadcast_to(np.asarray(reg, dtype=np.float64), (D,)))


def em(X, weights, means, covs, *, reg=1e-6, max_iter: int = 100, tol: float = 1e-3):
    """EM (see ``em_numpy``), run by the compiled loop of ``kernels.em_compiled``."""
    from kernels.em_compiled import em_loop

    X = np.ascontiguousarray(X, dtype=np.float64)
    w, mu, S = (np.array(a, dtype=np.float64) for a in (weights, means, covs))
    history = np.empty(max_iter + 1)
    h = em_loop(X, w, mu, S, reg_vector(reg, X.shape[1]), int(max_iter), float(tol), history)
    if h < 0:
        raise np.linalg.LinAlgError("a covariance is not positive definite; raise reg_covar")
    return w, mu, S, [float(v) for v in history[:h]]


def em_numpy(X, weights, means, covs, *, reg=1e-6, max_iter: int = 100, tol: float = 1e-3):
    """Run EM from the given parameters.

    Parameters
    ----------
    X : ndarray of shape (n_samples, n_features)
    weights, means, covs : initial parameters, shapes (K,), (K, D), (K, D, D).
    reg : added to the covariance diagonals after every M step (a scalar, or one value per feature).
    tol : stop when the mean log-likelihood per sample rises by less than this.

    Returns
    -------
    weights, means, covs, history : the fitted parameters and the mean log-likelihood before each M step
    and after the last one (EM never lets it fall).
    """
    X = np.asarray(X, dtype=np.float64)
    N, D = X.shape
    w, mu, S = (np.array(a, dtype=np.float64) for a in (weights, means, covs))
    eye = np.diag(reg_vector(reg, D))
    history = []
    for _ in range(max_iter):
        lp = log_prob(X, w, mu, S)
        lse = logsumexp0(lp)
        ll = float(lse.mean())
        if history and ll - history[-1] < tol:
            history.append(ll)
            break
        history.append(ll)
        resp = np.exp(lp - lse[None, :])
        nk = resp.sum(axis=1) + 10 * np.finfo(float).eps
        w = nk / N
        mu = (resp @ X) / nk[:, None]
        diff = X[None, :, :] - mu[:, None, :]
        S = (np.swapaxes(resp[:, :, None] * diff, 1, 2) @ diff) / nk[:, None, None] + eye
    else:
        history.append(mean_log_likelihood(X, w, mu, S))
    return w, mu, S, history
