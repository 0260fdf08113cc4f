"""What every stage's recording draws the same way: one colour per demo, and a Cartesian path out of a
dataset's channels. numpy only (the views themselves import rerun)."""

from __future__ import annotations

import numpy as np


def palette(k: int) -> tuple[int, int, int]:
    """The colour of demo (or series) ``k``: matplotlib's tab10, repeating."""
    colors = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
              (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]
    return colors[k % len(colors)]


def xyz_columns(channels) -> list[int | None] | None:
    """Indices of the x, y[, z] channels (``x``, ``y``, ``z`` or one joint's ``<J>.x``, ``<J>.y``,
    ``<J>.z``); None where there is no Cartesian path to draw."""
    names = list(channels)
    for pre in [""] + sorted({n.rsplit(".", 1)[0] + "." for n in names if "." in n}):
        if f"{pre}x" in names and f"{pre}y" in names:
            return [names.index(f"{pre}{a}") if f"{pre}{a}" in names else None for a in "xyz"]
    return None


def xyz(channels, values: np.ndarray) -> np.ndarray | None:
    """Positions (n, 3) of a Cartesian series (2-D drawings lie in z = 0), else None."""
    cols = xyz_columns(channels)
    if cols is None:
        return None
    return np.stack([values[:, c] if c is not None else np.zeros(len(values)) for c in cols], axis=1)
