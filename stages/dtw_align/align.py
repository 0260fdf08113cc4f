"""Aligning demonstrations with DTW: pairwise distances, the medoid, DBA, and resampling onto a reference.

All functions take plain arrays (a list of (n_k, d) series) and know nothing of stages or files.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from kernels.dtw import dtw_distance, dtw_path


def distance_matrix(series: list[np.ndarray], *, band=None, jobs: int = 1) -> np.ndarray:
    """Symmetric matrix of pairwise DTW costs, shape (n_series, n_series), zero diagonal. The kernel
    releases the GIL, so ``jobs`` threads compute pairs at once."""
    k = len(series)
    pairs = [(a, b) for a in range(k) for b in range(a + 1, k)]
    D = np.zeros((k, k))

    def one(ab):
        a, b = ab
        return dtw_distance(series[a], series[b], band=band)

    if jobs > 1 and len(pairs) > 1:
        with ThreadPoolExecutor(jobs) as ex:
            values = list(ex.map(one, pairs))
    else:
        values = [one(p) for p in pairs]
    for (a, b), v in zip(pairs, values):
        D[a, b] = D[b, a] = v
    return D


def medoid(D: np.ndarray) -> int:
    """Index of the series with the least total DTW cost to the others (the first of equals)."""
    return int(np.argmin(D.sum(axis=1)))


def project(reference_len: int, path: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (n, d) of a series onto the reference's indices: the mean of the samples the path
    matches to each reference index. Returns shape (reference_len, d)."""
    sums = np.zeros((reference_len,) + values.shape[1:])
    counts = np.zeros(reference_len)
    np.add.at(sums, path[:, 0], values[path[:, 1]])
    np.add.at(counts, path[:, 0], 1.0)
    return sums / counts.reshape((-1,) + (1,) * (values.ndim - 1))


@dataclass
class DBAResult:
    barycenter: np.ndarray
    history: list[float]  # summed cost of the barycenter to the series at each iteration's start, then final
    iterations: int
    converged: bool


def dba(series: list[np.ndarray], init: np.ndarray, *, iterations: int = 20, tol: float = 1e-6, band=None,
        checkpoint=None, jobs: int = 1) -> DBAResult:
    """DTW barycenter averaging (Petitjean, Ketterlin & Gancarski 2011).

    Each iteration aligns every series to the current barycenter and replaces each barycenter sample by
    the mean of the samples matched to it. With the squared Euclidean cost this is block-coordinate
    descent, so the summed cost never rises. Stops after ``iterations`` or when the cost falls by less
    than ``tol`` (relative).
    """
    b = np.array(init, dtype=np.float64)
    history: list[float] = []
    converged = False

    def align(s):
        return dtw_path(b, s, band=band, checkpoint=checkpoint)

    it = 0
    for it in range(1, iterations + 1):
        if jobs > 1:
            with ThreadPoolExecutor(jobs) as ex:
                results = list(ex.map(align, series))
        else:
            results = [align(s) for s in series]
        total = float(sum(c for _, c in results))
        history.append(total)
        if len(history) > 1 and history[-2] - total <= tol * max(history[-2], 1e-300):
            converged = True
            break
        sums = np.zeros_like(b)
        counts = np.zeros(len(b))
        for (p, _), s in zip(results, series):
            np.add.at(sums, p[:, 0], s[p[:, 1]])
            np.add.at(counts, p[:, 0], 1.0)
        b = sums / counts[:, None]
    else:
        history.append(float(sum(dtw_distance(b, s, band=band) for s in series)))
    return DBAResult(barycenter=b, history=history, iterations=it, converged=converged)
