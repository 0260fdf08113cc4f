"""The two robots: where their URDFs live and what their joints allow, read from the URDF itself
(no pybullet needed: joint limits are plain XML).

KUKA iiwa: ``pybullet_data``'s ``kuka_iiwa/model.urdf`` (joints ``lbr_iiwa_joint_1..7``).
Baxter: the ``example-robot-data`` package,
``cmeel.prefix/share/example-robot-data/robots/baxter_description/urdf/baxter.urdf``.
"""

from __future__ import annotations

import sys
import sysconfig
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

#: Read as data (the URDF and meshes), never imported: named here so that cache keys carry its version.
__distributions__ = ("example-robot-data",)

BAXTER_URDF = "cmeel.prefix/share/example-robot-data/robots/baxter_description/urdf/baxter.urdf"


@dataclass(frozen=True)
class JointLimit:
    name: str
    lower: float
    upper: float
    velocity: float | None


def urdf_path(robot: str) -> Path:
    """The URDF of ``robot`` ("kuka_iiwa" or "baxter") as installed with the project's packages."""
    if robot == "kuka_iiwa":
        import pybullet_data

        return Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf"
    if robot == "baxter":
        for base in {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *sys.path}:
            p = Path(base) / BAXTER_URDF
            if p.is_file():
                return p
        raise FileNotFoundError(f"Baxter URDF not found ({BAXTER_URDF} in site-packages); install example-robot-data")
    raise ValueError(f"Expected robot 'kuka_iiwa' or 'baxter', got {robot!r}")


@lru_cache(maxsize=None)
def joint_limits(robot: str) -> dict[str, JointLimit]:
    """Position limits (rad) of every revolute or prismatic joint of the robot's URDF."""
    root = ET.parse(urdf_path(robot)).getroot()
    out = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            v = lim.get("velocity")
            out[j.get("name")] = JointLimit(j.get("name"), float(lim.get("lower")), float(lim.get("upper")),
                                            float(v) if v is not None else None)
    return out


def _rpy_matrix(r: float, p: float, y: float):
    import numpy as np

    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def axis_angle(axis, angle):
    """Rotation matrices (..., 3, 3) about a fixed unit ``axis`` by ``angle`` (...) (Rodrigues)."""
    import numpy as np

    ax = np.asarray(axis, dtype=np.float64)
    ax = ax / np.linalg.norm(ax)
    K = np.array([[0, -ax[2], ax[1]], [ax[2], 0, -ax[0]], [-ax[1], ax[0], 0]])
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(a)[..., None, None], np.sin(a)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


@dataclass(frozen=True)
class Chain:
    """The serial chain of a URDF from ``base`` to ``tip``: per joint its name, type, fixed origin
    (rotation R, translation p, from the URDF's ``origin rpy/xyz``) and axis. ``fk`` poses it."""

    base: str
    tip: str
    names: tuple[str, ...]
    types: tuple[str, ...]
    children: tuple[str, ...]
    rotations: tuple
    translations: tuple
    axes: tuple

    def fk(self, q):
        """Frames of every child link for joint values ``q`` (..., n_movable), in the base frame:
        ``{link: (R (..., 3, 3), p (..., 3))}``. Vectorised over leading axes (frames)."""
        import numpy as np

        q = np.asarray(q, dtype=np.float64)
        lead = q.shape[:-1]
        R = np.broadcast_to(np.eye(3), lead + (3, 3)).copy()
        p = np.zeros(lead + (3,))
        out = {self.base: (R.copy(), p.copy())}
        k = 0
        for typ, child, Ro, po, ax in zip(self.types, self.children, self.rotations, self.translations, self.axes):
            p = p + R @ po
            R = R @ Ro
            if typ != "fixed":
                R = R @ axis_angle(ax, q[..., k])
                k += 1
            out[child] = (R.copy(), p.copy())
        return out


@lru_cache(maxsize=None)
def chain(robot: str, base: str, tip: str) -> Chain:
    """The joints from link ``base`` to link ``tip`` of the robot's URDF (plain XML; no pybullet)."""
    import numpy as np

    root = ET.parse(urdf_path(robot)).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    joints = []
    link = tip
    while link != base:
        if link not in by_child:
            raise ValueError(f"{urdf_path(robot).name}: no chain from link {base!r} to {tip!r}")
        j = by_child[link]
        joints.append(j)
        link = j.find("parent").get("link")
    joints.reverse()
    names, types, children, rots, trans, axes = [], [], [], [], [], []
    for j in joints:
        o = j.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        a = j.find("axis")
        names.append(j.get("name"))
        types.append(j.get("type"))
        children.append(j.find("child").get("link"))
        rots.append(_rpy_matrix(*rpy))
        trans.append(np.asarray(xyz))
        axes.append(tuple(float(v) for v in (a.get("xyz") if a is not None else "1 0 0").split()))
    return Chain(base, tip, tuple(names), tuple(types), tuple(children), tuple(rots), tuple(trans), tuple(axes))
