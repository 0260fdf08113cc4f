"""What every stage's time-series plots share: units in the names, legends in the emptiest corner, a joint's
position limits as lines with the samples beyond them marked, and the joints ordered so that the first tab is
the one a user must see (the largest violation, else the largest excursion). Views import this; it imports
rerun, so stages' compute modules never do."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stages import robots
from stages.viewkit import legend_corner

LIMIT = (230, 50, 50)
UI = rr.components.Radius.ui_points  # line widths on screen (3-D paths), whatever the drawing's size


def channel_limits(robot: str | None, channels) -> dict[str, tuple[float, float]]:
    """Channel -> (lower, upper) position limit (rad) for the channels that are joints of ``robot``."""
    if not robot:
        return {}
    try:
        lim = robots.joint_limits(robot)
    except (KeyError, ValueError, FileNotFoundError):
        return {}
    return {c: (lim[c].lower, lim[c].upper) for c in channels if c in lim}


def excess(y: np.ndarray, lo: float, hi: float) -> float:
    """How far (rad) the samples go beyond [lo, hi]; 0 inside."""
    y = np.asarray(y, dtype=float)
    return float(max(0.0, np.nanmax(y) - hi, lo - np.nanmin(y))) if len(y) else 0.0


def order_channels(channels, values, limits) -> list[int]:
    """Channel indices, the one to look at first: largest excursion beyond its limits, then the largest range
    (``values``: list of (n, c) arrays: demos or rollouts)."""
    def score(c):
        ys = [np.asarray(v)[:, c] for v in values if len(v)]
        y = np.concatenate(ys) if ys else np.zeros(0)
        out = excess(y, *limits[channels[c]]) if channels[c] in limits else 0.0
        return (-out, -(float(np.ptp(y)) if len(y) else 0.0))
    return sorted(range(len(channels)), key=score)


def limit_lines(rec, base: str, t0: float, t1: float, lo: float, hi: float, unit: str = "rad",
                what: str = "limit") -> None:
    """The lower and upper limits as two red lines over [t0, t1] under ``base/limits``."""
    times = rr.TimeColumn("time", duration=[t0, t1])
    for side, v in (("lower", lo), ("upper", hi)):
        path = f"{base}/limits/{side}"
        rec.log(path, rr.SeriesLines(names=f"{side} {what} [{unit}]", colors=[LIMIT], widths=1.5), static=True)
        rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=[v, v]))


def beyond_marks(rec, path: str, t, y, lo: float, hi: float, label: str) -> int:
    """Red crosses on the samples of ``y`` outside [lo, hi]; how many."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    out = (y < lo) | (y > hi)
    if out.any():
        rec.log(path, rr.SeriesPoints(names=f"{label}: beyond the limit", colors=[LIMIT], markers="cross",
                                      marker_sizes=3.0), static=True)
        rec.send_columns(path, indexes=[rr.TimeColumn("time", duration=t[out])],
                         columns=rr.Scalars.columns(scalars=y[out]))
    return int(out.sum())


def series_view(origin: str, name: str, series, **kw) -> rrb.TimeSeriesView:
    """A time-series view whose legend sits in the corner its ``series`` [(t, y), ...] leave emptiest."""
    return rrb.TimeSeriesView(origin=origin, name=name, plot_legend=rrb.PlotLegend(corner=legend_corner(series)),
                              **kw)


def eye_on(points: np.ndarray, up=(0.0, 0.0, 1.0)) -> rrb.EyeControls3D | None:
    """A camera that frames ``points`` (n, 3) whole: from the side their plane faces (a drawing is seen from
    above, tilted 30 degrees towards ``up``'s horizon), far enough for the largest extent to fit."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) < 2:
        return None
    centre = (p.min(0) + p.max(0)) / 2
    extent = float(np.ptp(p, axis=0).max()) or 1.0
    up = np.asarray(up, dtype=float)
    _, _, vt = np.linalg.svd(p - p.mean(0), full_matrices=False)
    normal = vt[-1] if np.dot(vt[-1], up) >= 0 else -vt[-1]
    side = np.cross(up, normal)
    if np.linalg.norm(side) < 1e-6:  # the drawing lies flat: tilt towards -y of the horizon
        side = np.cross(up, [1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.cross(up, [0.0, 1.0, 0.0])
    tilt = np.cross(side / np.linalg.norm(side), normal)
    view = np.cos(np.radians(30)) * normal + np.sin(np.radians(30)) * tilt / max(np.linalg.norm(tilt), 1e-12)
    return rrb.EyeControls3D(position=centre + 1.6 * extent * view, look_target=centre, eye_up=up)
