"""The floor on a mixture component's spread in time (``time_reg`` of ``gmm_gmr`` and ``bic_select``)."""

from __future__ import annotations

import numpy as np


def time_floor(time, K: int, fraction: float) -> float:
    """``fraction`` of the standard deviation of one of K equal slices of the time span, T / (K sqrt 12).

    K components cannot resolve the time span finer than about T / K: a component narrower than that
    fits one demo's detail, or the repeated samples DTW's warping leaves, and makes the GMR mean ripple
    where the demos disagree. Its square is added to every component's time variance after each M step."""
    return fraction * float(np.ptp(time)) / (K * np.sqrt(12.0))


def regularisation(time, K: int, D: int, reg_covar: float, fraction: float) -> np.ndarray:
    """The (D,) values EM adds to the covariance diagonals of a GMM over (time, D - 1 channels):
    ``reg_covar`` on every feature, plus the squared time floor on the time column (feature 0)."""
    reg = np.full(D, float(reg_covar))
    reg[0] += time_floor(time, K, fraction) ** 2
    return reg
