"""Multivariate DTW: the paper's recursion (eq 19) over the squared Euclidean local cost (eq 21), the
accumulated cost (eq 23) and the optimal warping path (eq 20), fast and in bounded memory.

    c(i, j) = ||x_i - y_j||^2
    D(i, j) = c(i, j) + min(D(i-1, j-1), D(i-1, j), D(i, j-1)),   D(0, 0) = c(0, 0)

The cost returned is D(n-1, m-1) itself: a sum of *squared* distances with no square root (dtaidistance
and tslearn return its square root).

How it is fast
--------------
The matrix is filled by anti-diagonals ``s = i + j``: the cells of one anti-diagonal do not depend on
each other, so the inner loops vectorise (the row-by-row order is bound by the latency of the
``min + add`` chain). The series are stored channel-major and the second one reversed, so both are read
contiguously along an anti-diagonal. Only three anti-diagonals are kept.

How the path stays small
------------------------
The forward pass keeps two consecutive anti-diagonals every ``checkpoint`` diagonals. The traceback
walks back block by block: from the current cell (i, j) it recomputes only the cells of the block that a
path from (i, j) can reach (rows <= i, columns <= j: a triangle of about checkpoint^2 / 2 cells), then
follows the minima. Memory is ``16 * (n + m) / K * min(n, m)`` bytes of checkpoints plus ``8 K^2`` for a
block; the default ``K = ((n + m) * min(n, m)) ** (1/3)`` minimises their sum (about 20 MiB at
n = m = 20000, 3 MiB at 5000) and recomputes only ~K / 2 cells per anti-diagonal, a few per cent of the fill.

Ties
----
The traceback prefers the diagonal step (i-1, j-1), then (i-1, j), then (i, j-1): among equal-cost
predecessors it takes the first in that order, so the path is deterministic.

Band
----
A Sakoe-Chiba band of half-width ``w`` cells around the line from (0, 0) to (n-1, m-1):
``|i (m-1) - j (n-1)| <= w * max(n-1, m-1)``. For n == m this is ``|i - j| <= w``; for different
lengths it follows the slope, so it always reaches the corner. ``w`` is raised to at least 1 so the band
is connected. Cells outside the band are infinite; a band never lowers the cost.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

INF = np.inf


@njit(cache=True, inline="always")
def _range(s, n, m, w, L, nm2):
    lo = s - m + 1
    if lo < 0:
        lo = 0
    hi = s
    if hi > n - 1:
        hi = n - 1
    if w >= 0 and nm2 > 0:
        # i (n + m - 2) in [s (n-1) - w L, s (n-1) + w L], with j = s - i
        a = s * (n - 1) - w * L
        b = s * (n - 1) + w * L
        blo = -((-a) // nm2)
        bhi = b // nm2
        if blo > lo:
            lo = blo
        if bhi < hi:
            hi = bhi
    return lo, hi


@njit(cache=True)
def _local(xT, yR, s, m, lo, hi, tmp):
    # 0-based loops over views: the index is provably non-negative, so numba emits no wrap-around
    # check and LLVM vectorises the loop.
    d = xT.shape[0]
    off = m - 1 - s
    t = tmp[lo:hi + 1]
    nn = hi + 1 - lo
    xa = xT[0, lo:hi + 1]
    ya = yR[0, off + lo:off + hi + 1]
    for k in range(nn):
        diff = xa[k] - ya[k]
        t[k] = diff * diff
    for c in range(1, d):
        xa = xT[c, lo:hi + 1]
        ya = yR[c, off + lo:off + hi + 1]
        for k in range(nn):
            diff = xa[k] - ya[k]
            t[k] += diff * diff


@njit(cache=True)
def _step(p2, p1, cur, tmp, lo, hi):
    """cur[i+1] = tmp[i] + min(p2[i], p1[i], p1[i+1]) for i in lo..hi (padded indices)."""
    nn = hi + 1 - lo
    a_ = p2[lo:hi + 1]
    b_ = p1[lo:hi + 1]
    c_ = p1[lo + 1:hi + 2]
    t_ = tmp[lo:hi + 1]
    o_ = cur[lo + 1:hi + 2]
    for k in range(nn):
        a = a_[k]
        b = b_[k]
        c = c_[k]
        a = b if b < a else a
        a = c if c < a else a
        o_[k] = t_[k] + a


@njit(cache=True, nogil=True)
def _forward(xT, yR, w, K, ck_vals, ck_off, store):
    """Fill by anti-diagonals; return D(n-1, m-1). With ``store``, keep diagonals s and s+1 for every s
    that is a multiple of K (and the last ones) in ``ck_vals`` at offsets ``ck_off[s // K, 0|1]``."""
    n = xT.shape[1]
    m = yR.shape[1]
    L = max(n - 1, m - 1)
    nm2 = n + m - 2
    S = n + m - 1
    p2 = np.full(n + 2, INF)
    p1 = np.full(n + 2, INF)
    cur = np.full(n + 2, INF)
    tmp = np.empty(n)
    for s in range(S):
        lo, hi = _range(s, n, m, w, L, nm2)
        _local(xT, yR, s, m, lo, hi, tmp)
        if s == 0:
            cur[1] = tmp[0]
        else:
            _step(p2, p1, cur, tmp, lo, hi)
        cur[lo] = INF
        cur[hi + 2] = INF
        if store:
            q = s // K
            r = s - q * K
            if r < 2:
                o = ck_off[q, r]
                for i in range(lo, hi + 1):
                    ck_vals[o + i - lo] = cur[i + 1]
        p2, p1, cur = p1, cur, p2
    return p1[n]


@njit(cache=True, nogil=True)
def _traceback(xT, yR, w, K, ck_vals, ck_off, path_i, path_j):
    """Walk back from (n-1, m-1) block by block (see the module docstring); return the path length."""
    n = xT.shape[1]
    m = yR.shape[1]
    L = max(n - 1, m - 1)
    nm2 = n + m - 2
    blk = np.full((K + 2, K + 3), INF)
    blo = np.zeros(K + 2, dtype=np.int64)
    tmp = np.empty(n)
    i = n - 1
    j = m - 1
    k = 0
    path_i[k] = i
    path_j[k] = j
    k += 1
    while i + j > 1:
        s_cur = i + j
        s0 = ((s_cur - 2) // K) * K
        # rows s0, s0 + 1 of the block come from the checkpoints, restricted to the triangle
        for r in range(2):
            s = s0 + r
            lo, hi = _range(s, n, m, w, L, nm2)
            tlo = max(lo, s - j)
            thi = min(hi, i)
            blo[r] = tlo
            o = ck_off[s0 // K, r]
            _borders(blk, r, tlo, thi)
            for ii in range(tlo, thi + 1):
                blk[r, ii - tlo + 1] = ck_vals[o + ii - lo]
        for s in range(s0 + 2, s_cur + 1):
            r = s - s0
            lo, hi = _range(s, n, m, w, L, nm2)
            tlo = max(lo, s - j)
            thi = min(hi, i)
            blo[r] = tlo
            _borders(blk, r, tlo, thi)
            if thi < tlo:
                continue
            _local(xT, yR, s, m, tlo, thi, tmp)
            b1 = blo[r - 1]
            b2 = blo[r - 2]
            for ii in range(tlo, thi + 1):
                # D(ii-1, jj-1) on s-2, D(ii-1, jj) and D(ii, jj-1) on s-1 (index ii-1 and ii)
                a = _get(blk, r - 2, b2, ii - 1)
                b = _get(blk, r - 1, b1, ii - 1)
                c = _get(blk, r - 1, b1, ii)
                if b < a:
                    a = b
                if c < a:
                    a = c
                blk[r, ii - tlo + 1] = tmp[ii] + a
        # follow the minima down to diagonal s0 + 1 or s0
        while i + j >= s0 + 2 and i + j > 1:
            r = i + j - s0
            if i == 0:
                j -= 1
            elif j == 0:
                i -= 1
            else:
                a = _get(blk, r - 2, blo[r - 2], i - 1)
                b = _get(blk, r - 1, blo[r - 1], i - 1)
                c = _get(blk, r - 1, blo[r - 1], i)
                if a <= b and a <= c:
                    i -= 1
                    j -= 1
                elif b <= c:
                    i -= 1
                else:
                    j -= 1
            path_i[k] = i
            path_j[k] = j
            k += 1
    if i + j == 1:
        path_i[k] = 0
        path_j[k] = 0
        k += 1
    return k


@njit(cache=True, inline="always")
def _borders(blk, r, tlo, thi):
    # Only the cells just outside a row's range are ever read besides the row itself (ranges move by
    # at most one cell per anti-diagonal), so only those are reset rather than the whole row.
    blk[r, 0] = INF
    t = thi - tlo + 2
    if t < 1:
        t = 1
    if t < blk.shape[1]:
        blk[r, t] = INF


@njit(cache=True, inline="always")
def _get(blk, r, lo, ii):
    t = ii - lo + 1
    if t < 0 or t >= blk.shape[1]:
        return INF
    return blk[r, t]


@njit(cache=True)
def _full_matrix(xT, yR, w):
    n = xT.shape[1]
    m = yR.shape[1]
    L = max(n - 1, m - 1)
    nm2 = n + m - 2
    D = np.full((n, m), INF)
    tmp = np.empty(n)
    for s in range(n + m - 1):
        lo, hi = _range(s, n, m, w, L, nm2)
        _local(xT, yR, s, m, lo, hi, tmp)
        for i in range(lo, hi + 1):
            jj = s - i
            if s == 0:
                D[0, 0] = tmp[0]
                continue
            a = D[i - 1, jj - 1] if i > 0 and jj > 0 else INF
            b = D[i - 1, jj] if i > 0 else INF
            c = D[i, jj - 1] if jj > 0 else INF
            D[i, jj] = tmp[i] + min(a, b, c)
    return D


# -- the public API ---------------------------------------------------------------------------------

def _check(x, y, name_x="x", name_y="y"):
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if y.ndim == 1:
        y = y[:, None]
    for a, nm in ((x, name_x), (y, name_y)):
        if a.ndim != 2:
            raise ValueError(f"Expected {nm} of shape (n_samples, n_channels), got an array of shape {a.shape}")
        if a.shape[0] == 0:
            raise ValueError(f"Expected {nm} with at least 1 sample, got 0")
        if not np.isfinite(a).all():
            i = int(np.argwhere(~np.isfinite(a))[0, 0])
            raise ValueError(f"Expected finite values in {nm}, found {a[i].tolist()} at sample {i}")
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"Expected {name_x} and {name_y} with the same number of channels, got "
                         f"{x.shape[1]} and {y.shape[1]}")
    return x, y


def band_cells(n: int, m: int, band: float | int | None) -> int:
    """Half-width of the band in cells of the longer series: ``None`` -> no band (-1); a float in
    (0, 1] -> that fraction of max(n, m); an int >= 1 -> that many cells. At least 1."""
    if band is None:
        return -1
    if isinstance(band, (bool, np.bool_)):
        raise ValueError(f"Expected band as None, a fraction in (0, 1] or a width in cells, got {band!r}")
    if isinstance(band, (int, np.integer)):
        if band < 1:
            raise ValueError(f"Expected a band width of at least 1 cell, got {band}")
        return int(band)
    band = float(band)
    if not 0 < band <= 1:
        raise ValueError(f"Expected a band fraction in (0, 1], got {band}")
    return max(1, int(math.ceil(band * max(n, m))))


def znormalize(x: np.ndarray) -> np.ndarray:
    """Each channel to zero mean and unit standard deviation (constant channels to zero)."""
    sd = x.std(axis=0)
    return (x - x.mean(axis=0)) / np.where(sd > 0, sd, 1.0)


def default_checkpoint(n: int, m: int) -> int:
    """Diagonals between checkpoints that minimise checkpoint + block memory: (S * min(n, m))^(1/3)."""
    return max(4, int(round(((n + m - 1) * min(n, m)) ** (1.0 / 3.0))))


def _prepare(x, y, znorm):
    x, y = _check(x, y)
    if znorm:
        x, y = znormalize(x), znormalize(y)
    xT = np.ascontiguousarray(x.T)
    yR = np.ascontiguousarray(y[::-1].T)
    return x, y, xT, yR


def dtw_distance(x, y, *, band=None, znorm=False) -> float:
    """Accumulated DTW cost D(n-1, m-1) (sum of squared Euclidean distances, eq 23), no path.

    Parameters
    ----------
    x : array-like of shape (n_samples_x, n_channels) or (n_samples_x,)
    y : array-like of shape (n_samples_y, n_channels) or (n_samples_y,)
    band : None, float in (0, 1] (fraction of the longer length) or int (cells); Sakoe-Chiba half-width.
    znorm : z-normalise each channel of each series first.
    """
    x, y, xT, yR = _prepare(x, y, znorm)
    w = band_cells(len(x), len(y), band)
    return float(_forward(xT, yR, w, 1, np.empty(0), np.zeros((1, 2), np.int64), False))


def _checkpoint_layout(n, m, w, K):
    S = n + m - 1
    L, nm2 = max(n - 1, m - 1), n + m - 2
    nq = (S + K - 1) // K
    off = np.zeros((nq, 2), dtype=np.int64)
    total = 0
    for q in range(nq):
        for r in range(2):
            s = q * K + r
            if s < S:
                lo, hi = _range(s, n, m, w, L, nm2)
                off[q, r] = total
                total += max(hi - lo + 1, 0)
    return off, total


def dtw_path(x, y, *, band=None, znorm=False, checkpoint: int | None = None):
    """Optimal warping path (eq 20) and accumulated cost, in bounded memory.

    Parameters
    ----------
    x, y, band, znorm : as in ``dtw_distance``.
    checkpoint : anti-diagonals between checkpoints (the speed / memory trade-off); default
        ``default_checkpoint(n, m)``. Memory ~ 16 (n+m) min(n,m) / K + 8 K^2 bytes.

    Returns
    -------
    path : ndarray of shape (path_length, 2), int64: (i, j) from (0, 0) to (n-1, m-1), steps (1, 0),
        (0, 1) or (1, 1).
    cost : float, D(n-1, m-1).
    """
    x, y, xT, yR = _prepare(x, y, znorm)
    n, m = len(x), len(y)
    w = band_cells(n, m, band)
    K = default_checkpoint(n, m) if checkpoint is None else int(checkpoint)
    if K < 2:
        raise ValueError(f"Expected checkpoint >= 2, got {K}")
    off, total = _checkpoint_layout(n, m, w, K)
    vals = np.empty(total)
    cost = float(_forward(xT, yR, w, K, vals, off, True))
    if not np.isfinite(cost):
        raise ValueError("no warping path within the band")  # pragma: no cover - the band is connected
    pi = np.empty(n + m - 1, dtype=np.int64)
    pj = np.empty(n + m - 1, dtype=np.int64)
    k = _traceback(xT, yR, w, K, vals, off, pi, pj)
    return np.stack([pi[:k][::-1], pj[:k][::-1]], axis=1), cost


def accumulated_cost_matrix(x, y, *, band=None, znorm=False) -> np.ndarray:
    """The full matrix D of shape (n, m) (for display and tests: memory n * m * 8 bytes)."""
    x, y, xT, yR = _prepare(x, y, znorm)
    return _full_matrix(xT, yR, band_cells(len(x), len(y), band))


def path_cost(x, y, path) -> float:
    """Sum of the local costs along ``path``."""
    x, y = _check(x, y)
    path = np.asarray(path)
    return float(np.sum((x[path[:, 0]] - y[path[:, 1]]) ** 2))


def warmup() -> float:
    """Compile (or load from numba's cache) every kernel; return the seconds it took."""
    import time

    t0 = time.perf_counter()
    a = np.random.default_rng(0).normal(size=(7, 2))
    dtw_path(a, a[:5], checkpoint=2)
    dtw_distance(a, a[:5], band=1)
    accumulated_cost_matrix(a, a)
    return time.perf_counter() - t0
