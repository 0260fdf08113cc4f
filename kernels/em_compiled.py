"""The EM loop of ``kernels.em`` compiled with numba: per iteration one pass over the samples
for the E step (log-sum-exp per sample) and the sufficient statistics of the M step, with each
component's Cholesky factor computed in place. Same updates as the numpy version, ~10x faster on the
small-D, many-sample data of trajectories."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _chol_inv(S, Linv, logdet):
    """For each component: L = chol(S_k), Linv_k = L^-1 (lower), logdet_k = log det S_k."""
    K, D, _ = S.shape
    L = np.zeros((D, D))
    for k in range(K):
        for i in range(D):
            for j in range(i + 1):
                acc = S[k, i, j]
                for p in range(j):
                    acc -= L[i, p] * L[j, p]
                if i == j:
                    if acc <= 0.0:
                        return False
                    L[i, i] = math.sqrt(acc)
                else:
                    L[i, j] = acc / L[j, j]
        ld = 0.0
        for i in range(D):
            ld += 2.0 * math.log(L[i, i])
        logdet[k] = ld
        # invert the lower-triangular L by forward substitution
        for c in range(D):
            for i in range(D):
                if i < c:
                    Linv[k, i, c] = 0.0
                    continue
                acc = 1.0 if i == c else 0.0
                for p in range(c, i):
                    acc -= L[i, p] * Linv[k, p, c]
                Linv[k, i, c] = acc / L[i, i]
    return True


@njit(cache=True, nogil=True)
def em_loop(X, w, mu, S, reg, max_iter, tol, history):
    """EM in place on (w, mu, S), ``reg`` (D,) added to the covariance diagonals after every M step;
    ``history`` (max_iter + 1,) receives the mean log-likelihood before
    each M step and after the last. Returns the number of entries written (negative: a covariance
    stopped being positive definite)."""
    N, D = X.shape
    K = w.shape[0]
    Linv = np.zeros((K, D, D))
    logdet = np.zeros(K)
    lp = np.zeros(K)
    lw = np.zeros(K)
    nk = np.zeros(K)
    sx = np.zeros((K, D))
    sxx = np.zeros((K, D, D))
    c0 = D * math.log(2.0 * math.pi)
    h = 0
    for it in range(max_iter + 1):
        if not _chol_inv(S, Linv, logdet):
            return -1
        nk[:] = 0.0
        sx[:] = 0.0
        sxx[:] = 0.0
        total = 0.0
        for k in range(K):
            lw[k] = math.log(w[k]) - 0.5 * (logdet[k] + c0)
        for n in range(N):
            mx = -np.inf
            for k in range(K):
                q = 0.0
                for i in range(D):
                    acc = 0.0
                    for j in range(i + 1):
                        acc += Linv[k, i, j] * (X[n, j] - mu[k, j])
                    q += acc * acc
                lp[k] = lw[k] - 0.5 * q
                if lp[k] > mx:
                    mx = lp[k]
            s = 0.0
            for k in range(K):
                # a component more than e^50 below the best one holds < 2e-22 of the sample: exactly 0
                dlt = lp[k] - mx
                lp[k] = math.exp(dlt) if dlt > -50.0 else 0.0
                s += lp[k]
            total += mx + math.log(s)
            for k in range(K):
                if lp[k] == 0.0:
                    continue
                r = lp[k] / s
                nk[k] += r
                for i in range(D):
                    sx[k, i] += r * X[n, i]
                    for j in range(i + 1):
                        sxx[k, i, j] += r * X[n, i] * X[n, j]
        ll = total / N
        history[h] = ll
        h += 1
        if it == max_iter or (h > 1 and ll - history[h - 2] < tol):
            return h
        for k in range(K):
            nkk = nk[k] + 1e-15
            w[k] = nkk / N
            for i in range(D):
                mu[k, i] = sx[k, i] / nkk
            for i in range(D):
                for j in range(i + 1):
                    v = sxx[k, i, j] / nkk - mu[k, i] * mu[k, j]
                    if i == j:
                        v += reg[i]
                    S[k, i, j] = v
                    S[k, j, i] = v
    return h


@njit(cache=True, nogil=True)
def gmr_1d(priors, mu_in, var_in, mu_out, gain, S_k, u, mean, cov, h):
    """GMR for one input dimension (time or phase): per point, responsibilities in the log domain, then
    the mixture's mean and covariance (eqs 34-37). gain (K, O) = S_out,in / S_in; S_k (K, O, O)."""
    N = u.shape[0]
    K, O = mu_out.shape
    lw = np.empty(K)
    mk = np.empty((K, O))
    for k in range(K):
        lw[k] = math.log(priors[k]) - 0.5 * math.log(2.0 * math.pi * var_in[k])
    lp = np.empty(K)
    for n in range(N):
        mx = -np.inf
        for k in range(K):
            d = u[n] - mu_in[k]
            lp[k] = lw[k] - 0.5 * d * d / var_in[k]
            if lp[k] > mx:
                mx = lp[k]
        s = 0.0
        for k in range(K):
            lp[k] = math.exp(lp[k] - mx)
            s += lp[k]
        for o in range(O):
            mean[n, o] = 0.0
            for p in range(O):
                cov[n, o, p] = 0.0
        for k in range(K):
            hk = lp[k] / s
            h[n, k] = hk
            d = u[n] - mu_in[k]
            for o in range(O):
                mk[k, o] = mu_out[k, o] + gain[k, o] * d
                mean[n, o] += hk * mk[k, o]
            for o in range(O):
                for p in range(O):
                    cov[n, o, p] += hk * (S_k[k, o, p] + mk[k, o] * mk[k, p])
        for o in range(O):
            for p in range(O):
                cov[n, o, p] -= mean[n, o] * mean[n, p]
