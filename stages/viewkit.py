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


def unit_of(units, per: str = "") -> str:
    """One unit for several channels (``m``, ``rad``; ``per`` appends a time power: ``"/s"``, ``"/s²"``), or
    ``"channel units"`` when they differ."""
    u = sorted(set(units))
    if len(u) != 1:
        return "channel units" + (f"{per}" if per else "")
    return f"{u[0]}{per}"


def scaled_unit(units) -> tuple[float, str]:
    """(factor, label) to show small errors of channels in ``units``: metres as mm, radians as mrad."""
    u = sorted(set(units))
    if u == ["m"]:
        return 1e3, "mm"
    if u == ["rad"]:
        return 1e3, "mrad"
    return 1.0, unit_of(units)


def legend_corner(series) -> str:
    """The corner of a time-series plot where the legend covers the least data: ``series`` is a list of
    (t, y) arrays; the plot's box is their joint range, each corner a quarter of its width and a third of its
    height. One of Rerun's ``rrb.Corner2D`` names."""
    ts = [np.asarray(t, dtype=float) for t, _ in series]
    ys = [np.asarray(y, dtype=float) for _, y in series]
    if not ts or not sum(len(t) for t in ts):
        return "RightTop"
    t = np.concatenate(ts)
    y = np.concatenate(ys)
    ok = np.isfinite(t) & np.isfinite(y)
    t, y = t[ok], y[ok]
    if not len(t):
        return "RightTop"
    u = (t - t.min()) / max(np.ptp(t), 1e-12)
    v = (y - y.min()) / max(np.ptp(y), 1e-12)
    counts = {"LeftTop": ((u < 0.25) & (v > 2 / 3)).sum(), "RightTop": ((u > 0.75) & (v > 2 / 3)).sum(),
              "LeftBottom": ((u < 0.25) & (v < 1 / 3)).sum(), "RightBottom": ((u > 0.75) & (v < 1 / 3)).sum()}
    return min(counts, key=lambda k: (counts[k], k != "RightTop"))
