"""The floor on a mixture component's spread in time (``time_reg`` of ``gmm_gmr`` and ``bic_select``)."""

from __future__ import annotations

import numpy as np


def time_floor(time, K: int, fraction: float) -> float:
    """``fraction`` of the standard deviation of one of K equal slices of the time span, T / (K sqrt 12).

    K components cannot resolve the time span finer than about T / K: a component narrower than that
    fits one demo's detail, or the repeated samples DTW's warping leaves, and makes the GMR mean ripple
    where the demos disagree. Its square is added to every component's time variance after each M step."""
    return fraction * float(np.ptp(time)) / (K * np.sqrt(12.0))
