"""Gaussian mixture regression (paper eqs 32-37), vectorised over all query points.

For a GMM over z = (z_in, z_out) with priors pi_k, means mu_k and covariances Sigma_k, the conditional
of z_out given z_in = u is again a mixture:

    h_k(u)      = pi_k N(u; mu_in,k, S_in,k) / sum_j pi_j N(u; mu_in,j, S_in,j)          (eq 34)
    mu_k(u)     = mu_out,k + S_out,in,k S_in,k^-1 (u - mu_in,k)                          (eq 33)
    S_k         = S_out,k - S_out,in,k S_in,k^-1 S_in,out,k                              (eq 35)
    mean(u)     = sum_k h_k(u) mu_k(u)                                                   (eq 36)
    cov(u)      = sum_k h_k(u) (S_k + mu_k(u) mu_k(u)^T) - mean(u) mean(u)^T             (eq 37)

The responsibilities h_k are computed in the log domain (log-sum-exp): far from every component the
densities underflow to 0 in linear arithmetic and the ratio would be 0/0.
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp


def gmr(priors, means, covariances, u, in_idx, out_idx):
    """Conditional mean and covariance of ``z[out_idx]`` given ``z[in_idx] = u``.

    Parameters
    ----------
    priors : array-like of shape (n_components,)
    means : array-like of shape (n_components, n_features)
    covariances : array-like of shape (n_components, n_features, n_features)
    u : array-like of shape (n_points, n_in) or (n_points,)
    in_idx, out_idx : sequences of feature indices.

    Returns
    -------
    mean : ndarray of shape (n_points, n_out)
    cov : ndarray of shape (n_points, n_out, n_out)
    h : ndarray of shape (n_points, n_components), the responsibilities.
    """
    priors = np.asarray(priors, dtype=np.float64)
    means = np.asarray(means, dtype=np.float64)
    cov = np.asarray(covariances, dtype=np.float64)
    K, D = means.shape
    if priors.shape != (K,) or cov.shape != (K, D, D):
        raise ValueError(f"Expected priors of shape ({K},) and covariances of shape ({K}, {D}, {D}), got "
                         f"{priors.shape} and {cov.shape}")
    ii, oo = np.asarray(in_idx), np.asarray(out_idx)
    u = np.asarray(u, dtype=np.float64)
    if u.ndim == 1:
        u = u[:, None]
    if u.shape[1] != len(ii):
        raise ValueError(f"Expected u with {len(ii)} input column(s), got {u.shape[1]}")
    S_in = cov[:, ii[:, None], ii[None, :]]  # (K, I, I)
    S_oi = cov[:, oo[:, None], ii[None, :]]  # (K, O, I)
    S_oo = cov[:, oo[:, None], oo[None, :]]  # (K, O, O)
    mu_in, mu_out = means[:, ii], means[:, oo]
    if len(ii) == 1:  # time or phase in: the compiled loop of kernels.em_compiled
        from kernels.em_compiled import gmr_1d

        var = S_in[:, 0, 0]
        gain1 = S_oi[:, :, 0] / var[:, None]
        Sk = S_oo - gain1[:, :, None] * S_oi[:, None, :, 0]
        N, O = len(u), len(oo)
        mean, covo, h = np.empty((N, O)), np.empty((N, O, O)), np.empty((N, K))
        gmr_1d(priors, np.ascontiguousarray(mu_in[:, 0]), np.ascontiguousarray(var), np.ascontiguousarray(mu_out),
               np.ascontiguousarray(gain1), np.ascontiguousarray(Sk), np.ascontiguousarray(u[:, 0]), mean, covo, h)
        return mean, covo, h
    L = np.linalg.cholesky(S_in)  # (K, I, I)
    diff = u[None, :, :] - mu_in[:, None, :]  # (K, N, I)
    # solve L y = diff^T per component: Mahalanobis distances and the regression gain
    y = np.linalg.solve(L, np.swapaxes(diff, 1, 2))  # (K, I, N)
    maha = np.sum(y * y, axis=1)  # (K, N)
    logdet = 2.0 * np.sum(np.log(np.diagonal(L, axis1=1, axis2=2)), axis=1)  # (K,)
    logp = np.log(priors)[:, None] - 0.5 * (maha + logdet[:, None] + len(ii) * np.log(2 * np.pi))
    logh = logp - logsumexp(logp, axis=0, keepdims=True)
    h = np.exp(logh).T  # (N, K)
    gain = np.swapaxes(np.linalg.solve(S_in, np.swapaxes(S_oi, 1, 2)), 1, 2)  # (K, O, I) = S_oi S_in^-1
    mu_k = mu_out[:, None, :] + np.einsum("koi,kni->kno", gain, diff)  # (K, N, O)
    S_k = S_oo - np.einsum("koi,kpi->kop", gain, S_oi)  # (K, O, O)
    mean = np.einsum("nk,kno->no", h, mu_k)
    second = np.einsum("nk,kop->nop", h, S_k) + np.einsum("nk,kno,knp->nop", h, mu_k, mu_k)
    covo = second - mean[:, :, None] * mean[:, None, :]
    return mean, 0.5 * (covo + np.swapaxes(covo, 1, 2)), h
