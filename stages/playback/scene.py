"""Where things are (numpy, scipy; no simulator): a drawing placed on a sheet, the sheet as a body, the
pen's orientation.

A 2-D drawing point (x, y) lands on the sheet at ``origin + scale ((x - cx) ex + (y - cy) ey)``: (cx, cy) the
centre of the reproduction's bounding box, ex the plane's ``x_axis`` made orthogonal to its unit normal n,
ey = n x ex (so (ex, ey, n) is right-handed and the drawing is seen from the pen's side as drawn)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from stages.schema import Body, Plane

SHEET_THICKNESS = 0.002  # m: the sheet (a board) is a thin box whose top face is the drawing plane


@dataclass(frozen=True)
class Placement:
    origin: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    n: np.ndarray
    centre: np.ndarray  # (2,) drawing coordinates put on the origin
    scale: float
    size: tuple

    def world(self, xy: np.ndarray) -> np.ndarray:
        """Drawing points (..., 2) -> points on the sheet (..., 3), robot base frame."""
        d = (np.asarray(xy, dtype=float)[..., :2] - self.centre) * self.scale
        return self.origin + d[..., :1] * self.ex + d[..., 1:2] * self.ey

    def in_plane(self, p: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> (u, v, w): along ex, along ey (m, from the origin), and the height above
        the sheet along n."""
        d = np.asarray(p, dtype=float) - self.origin
        return np.stack([d @ self.ex, d @ self.ey, d @ self.n], axis=-1)

    def rotation(self) -> np.ndarray:
        """The pen's frame: its z (the tool axis) into the sheet (-n), its x along the drawing's x."""
        return np.stack([self.ex, -self.ey, -self.n], axis=1)

    def sheet(self, name: str = "sheet") -> "Solid":
        """The sheet as a collision body (not an obstacle): a thin box just under the plane, oriented with it."""
        R = np.stack([self.ex, self.ey, self.n], axis=1)
        return Solid(name, "box", self.origin - 0.5 * SHEET_THICKNESS * self.n,
                     np.array([self.size[0], self.size[1], SHEET_THICKNESS]), quaternion(R), False)


@dataclass(frozen=True)
class Solid:
    """A body of the world: box (``size`` full edges) or sphere (``size[0]`` its radius), posed by
    ``center`` and ``orientation`` (x, y, z, w); ``obstacle``: the arm must keep its clearance from it."""

    name: str
    kind: str
    center: np.ndarray
    size: np.ndarray
    orientation: np.ndarray
    obstacle: bool

    def z_range(self) -> tuple[float, float]:
        """The lowest and highest world z of the body (m)."""
        if self.kind == "box":
            half = np.abs(Rotation.from_quat(self.orientation).as_matrix()[2]) @ (self.size / 2)
        else:
            half = float(self.size[0])
        return float(self.center[2] - half), float(self.center[2] + half)

    @classmethod
    def of(cls, b: Body) -> "Solid":
        size = np.asarray(b.size if b.kind == "box" else (b.radius,), dtype=float)
        return cls(b.name, b.kind, np.asarray(b.center, dtype=float), size, np.array([0.0, 0, 0, 1]), b.obstacle)


def placement(plane: Plane, reference_xy: np.ndarray) -> Placement:
    """The drawing's placement on ``plane``; ``reference_xy`` (n, 2) is the reproduction (its bounding box is
    centred on the sheet; with ``scale = "fit"`` it is also scaled to fill the sheet less the margin)."""
    n = np.asarray(plane.normal, dtype=float)
    n = n / np.linalg.norm(n)
    ex = np.asarray(plane.x_axis, dtype=float)
    ex = ex - (ex @ n) * n
    ex = ex / np.linalg.norm(ex)
    ey = np.cross(n, ex)
    ref = np.asarray(reference_xy, dtype=float)[:, :2]
    lo, hi = ref.min(axis=0), ref.max(axis=0)
    centre = 0.5 * (lo + hi)
    if plane.scale == "fit":
        span = np.maximum(hi - lo, 1e-12)
        room = np.asarray(plane.size, dtype=float) - 2 * plane.margin
        scale = float(np.min(room / span))
    else:
        scale = float(plane.scale)
    return Placement(np.asarray(plane.origin, dtype=float), ex, ey, n, centre, scale, tuple(plane.size))


def quaternion(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> quaternion (x, y, z, w), as PyBullet and Rerun take it."""
    return Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat()
