"""Kinect tracking states and jitter: which frames of an arm can be used, short gaps bridged by
interpolation, long ones cut, and a Savitzky-Golay filter on the positions.

The filter runs on joint positions in the body frame, after the gaps are filled and before any angle is
computed: positions vary smoothly and never wrap, whereas the angles wrap at +-pi and are undefined in
degenerate frames, where a filter would spread a bridged value into its neighbours.
"""

from __future__ import annotations

import numpy as np

from stages.types import INFERRED, TRACKED


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open [start, stop) runs of True in a 1-D boolean array."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(np.int8))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def fill_gaps(time: np.ndarray, pos: np.ndarray, state: np.ndarray, max_gap_s: float, trust_inferred: bool):
    """Interpolate each joint linearly over runs of untrusted frames no longer than ``max_gap_s``
    between two trusted frames; mark every other untrusted frame for cutting.

    pos (n, J, 3), state (n, J). Returns (filled positions, keep mask (n,), counts)."""
    ok_state = (state >= INFERRED) if trust_inferred else (state == TRACKED)
    pos = pos.copy()
    keep = np.ones(len(time), bool)
    bridged = np.zeros(len(time), bool)
    for j in range(pos.shape[1]):
        for a, b in runs(~ok_state[:, j]):
            if a > 0 and b < len(time) and time[b] - time[a - 1] <= max_gap_s + 1e-9:
                f = (time[a:b] - time[a - 1]) / (time[b] - time[a - 1])
                pos[a:b, j] = (1 - f)[:, None] * pos[a - 1, j] + f[:, None] * pos[b, j]
                bridged[a:b] = True
            else:
                keep[a:b] = False
    counts = {
        "inferred_joint_samples": int(np.sum(state == INFERRED)),
        "not_tracked_joint_samples": int(np.sum(state < INFERRED)),
        "frames_interpolated": int(np.sum(bridged & keep)),
        "frames_cut": int(np.sum(~keep)),
    }
    return pos, keep, counts


def smooth(time: np.ndarray, pos: np.ndarray, window_s: float, order: int) -> np.ndarray:
    """Savitzky-Golay along time (window in seconds at the capture's median rate, odd, > order); the
    series is returned unchanged when it is too short for the window."""
    if window_s <= 0 or len(time) < 3:
        return pos
    dt = float(np.median(np.diff(time)))
    win = int(round(window_s / dt)) | 1
    win = min(win, len(time) if len(time) % 2 else len(time) - 1)
    if win <= order:
        return pos
    from scipy.signal import savgol_filter  # 0.5 s to import: only where a skeleton is smoothed

    return savgol_filter(pos, win, order, axis=0, mode="interp")


def bridge(time: np.ndarray, angle: np.ndarray, defined: np.ndarray) -> np.ndarray:
    """An angle series with its undefined frames replaced by interpolation (in time) of the unwrapped
    defined ones, held at the ends; the whole series is continuous (unwrapped) afterwards."""
    if defined.all():
        return np.unwrap(angle)
    if not defined.any():
        return np.zeros_like(angle)
    td, ad = time[defined], np.unwrap(angle[defined])
    out = np.interp(time, td, ad)
    return out
