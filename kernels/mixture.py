"""GMM fitting helpers over (time, channels) data: the data matrix from aligned demos, a time-based or
k-means initialisation, effective sample size, and BIC (paper eq 31)."""

from __future__ import annotations

import numpy as np

from kernels.em import reg_vector


def data_matrix(time: np.ndarray, aligned: np.ndarray, stride: int = 1) -> np.ndarray:
    """Stack aligned demos (n_demos, n_ref, n_channels) with the shared time into (n, 1 + n_channels)."""
    n_demos, L, _ = aligned.shape
    t = np.asarray(time)[::stride]
    return np.concatenate([np.c_[t, a[::stride]] for a in aligned])


def n_parameters(K: int, D: int) -> int:
    """Free parameters of a full-covariance GMM: K - 1 priors, K D means, K D (D + 1) / 2 covariances."""
    return (K - 1) + K * D + K * D * (D + 1) // 2


def bic(log_likelihood: float, K: int, D: int, n: float) -> float:
    """Paper eq 31: BIC = -2 L + n_p log(n)."""
    return -2.0 * log_likelihood + n_parameters(K, D) * np.log(n)


def integrated_autocorrelation_time(residuals: np.ndarray) -> float:
    """tau = 1 + 2 sum_k rho_k of residual series (n_series, n, n_channels), rho averaged over series and
    channels, truncated by Geyer's initial positive sequence (pairs rho_2m+1 + rho_2m+2 while positive).
    n / tau samples carry as much information as independent ones would."""
    S, L, C = residuals.shape
    acf = np.zeros(L)
    count = 0
    for s in range(S):
        for c in range(C):
            x = residuals[s, :, c] - residuals[s, :, c].mean()
            f = np.fft.rfft(x, 2 * L)
            a = np.fft.irfft(f * np.conj(f))[:L]
            if a[0] > 0:
                acf += a / a[0]
                count += 1
    if count == 0:
        return 1.0
    acf /= count
    tau = 1.0
    for m in range((L - 1) // 2):
        pair = acf[2 * m + 1] + acf[2 * m + 2]
        if pair <= 0:
            break
        tau += 2.0 * pair
    return float(tau)


def fit_time_em(X: np.ndarray, K: int, *, reg: float, max_iter: int = 100, tol: float = 1e-3):
    """Time-based initialisation, then the vectorised EM of ``kernels.em``; returns
    (weights, means, covariances, mean log-likelihood history)."""
    from kernels.em import em

    w, mu, prec = time_based_init(X, K, reg)
    return em(X, w, mu, np.linalg.inv(prec), reg=reg, max_iter=max_iter, tol=tol)


def time_based_init(X: np.ndarray, K: int, reg: float):
    """Priors, means and precisions of K components from K equal slices of the time column (as in
    Calinon's pbdlib): on trajectory data EM starts next to its optimum and needs few iterations."""
    t = X[:, 0]
    edges = np.quantile(t, np.linspace(0, 1, K + 1))
    idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, K - 1)
    D = X.shape[1]
    w, mu, prec = np.zeros(K), np.zeros((K, D)), np.zeros((K, D, D))
    for k in range(K):
        sel = X[idx == k]
        if len(sel) < 2:
            sel = X[np.argsort(np.abs(t - 0.5 * (edges[k] + edges[k + 1])))[: max(D + 1, 2)]]
        w[k] = max(len(sel), 1)
        mu[k] = sel.mean(axis=0)
        cov = np.cov(sel.T) + np.diag(reg_vector(reg, D))
        prec[k] = np.linalg.inv(cov)
    return w / w.sum(), mu, prec


class FittedGMM:
    """The fitted parameters, named as scikit-learn names them."""

    def __init__(self, w, mu, S, history, max_iter):
        self.weights_, self.means_, self.covariances_ = w, mu, S
        self.n_iter_ = len(history) - 1
        self.history = history
        self.converged_ = self.n_iter_ < max_iter  # stopped by tol, not by the iteration cap
        self.lower_bound_ = history[-1]
        self.n_components = len(w)

    def score(self, X):
        from kernels.em import mean_log_likelihood

        return mean_log_likelihood(X, self.weights_, self.means_, self.covariances_)


def kmeans_init(X: np.ndarray, K: int, reg: float, seed: int):
    """A hard k-means partition (``kernels.kmeans``: greedy k-means++ and Lloyd, as scikit-learn's
    ``KMeans`` and ``GaussianMixture(init_params="kmeans")`` do) turned into priors, means and covariances."""
    from kernels.kmeans import kmeans

    labels = kmeans(X, K, seed=seed)[0]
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
