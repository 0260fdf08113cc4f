"""k-means (Lloyd) with greedy k-means++ seeding, as scikit-learn's ``KMeans(n_init=1)`` does it.

Why not scikit-learn itself: importing ``sklearn.cluster`` takes 0.7 s on this machine (it pulls in
``scipy.stats``), a third of a whole cold LASA run, for an initial partition of a few thousand points.
The algorithm is the same (greedy k-means++ with 2 + ln K candidates per centre, Lloyd iterations until
the centres move less than ``tol`` times the data's mean variance, an emptied cluster re-seeded at the
point farthest from its centre); the random streams differ, so partitions match scikit-learn's in
quality (inertia, tested), not point for point.
"""

from __future__ import annotations

import numpy as np


def _sq_dist(X: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Squared distances (n, k) of the rows of X to the rows of C."""
    d = (X * X).sum(1)[:, None] - 2.0 * X @ C.T + (C * C).sum(1)[None, :]
    return np.maximum(d, 0.0)


def kmeans_plusplus(X: np.ndarray, K: int, rng: np.random.Generator) -> np.ndarray:
    """K initial centres: the first uniformly, each next one the best of 2 + ln K candidates drawn with
    probability proportional to the squared distance to the nearest centre so far (Arthur and
    Vassilvitskii 2007, greedy variant)."""
    n = len(X)
    trials = 2 + int(np.log(K))
    centres = np.empty((K, X.shape[1]))
    centres[0] = X[rng.integers(n)]
    closest = _sq_dist(X, centres[:1])[:, 0]
    for c in range(1, K):
        total = closest.sum()
        if total <= 0:  # fewer distinct points than centres: repeat one
            centres[c] = X[rng.integers(n)]
            continue
        cand = np.searchsorted(np.cumsum(closest), rng.random(trials) * total)
        cand = np.minimum(cand, n - 1)
        d = np.minimum(closest[None, :], _sq_dist(X, X[cand]).T)  # (trials, n)
        best = int(np.argmin(d.sum(1)))
        centres[c] = X[cand[best]]
        closest = d[best]
    return centres


def kmeans(X: np.ndarray, K: int, *, seed: int = 0, max_iter: int = 300, tol: float = 1e-4):
    """Labels (n,), centres (K, D) and inertia of a k-means partition of X (n, D) into K clusters."""
    X = np.ascontiguousarray(X, dtype=np.float64)
    if not 1 <= K <= len(X):
        raise ValueError(f"Expected 1 <= K <= {len(X)} samples, got K = {K}")
    rng = np.random.default_rng(seed)
    centres = kmeans_plusplus(X, K, rng)
    threshold = tol * float(np.mean(np.var(X, axis=0)))
    for _ in range(max_iter):
        d = _sq_dist(X, centres)
        labels = np.argmin(d, axis=1)
        counts = np.bincount(labels, minlength=K)
        new = np.stack([np.bincount(labels, weights=X[:, j], minlength=K) for j in range(X.shape[1])], axis=1)
        empty = counts == 0
        new[~empty] /= counts[~empty, None]
        if empty.any():  # re-seed at the points farthest from their centres
            far = np.argsort(-d[np.arange(len(X)), labels])[: int(empty.sum())]
            new[empty] = X[far]
        shift = float(np.sum((new - centres) ** 2))
        centres = new
        if shift <= threshold:
            break
    d = _sq_dist(X, centres)
    labels = np.argmin(d, axis=1)
    return labels, centres, float(d[np.arange(len(X)), labels].sum())
