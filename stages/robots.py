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


#: Rated axis speeds (rad/s) that playback checks joint speeds against, A1..A7. KUKA's data sheets list them in
#: deg/s: LBR iiwa 7 R800 98, 98, 100, 130, 140, 180, 180; LBR iiwa 14 R820 85, 85, 100, 75, 130, 135, 135 (a
#: public iiwa 14 R820 model, e.g. iiwa_stack's, gives A1 1.4834 rad/s = 85 deg/s). pybullet_data's iiwa URDF
#: says 10 rad/s for every joint, which is not a limit of the real arm. Baxter: its URDF's velocity limits
#: (1.5 rad/s for s0..e1, 4.0 for w0..w2, as Rethink publishes them).
RATED_SPEED_DEG_S = {
    "iiwa7_r800": (98.0, 98.0, 100.0, 130.0, 140.0, 180.0, 180.0),
    "iiwa14_r820": (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0),
}
KUKA_JOINTS = tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))

#: Baxter's "untucked" pose (Rethink's baxter_tools tuck_arms.py), where the arm no channel drives is parked.
BAXTER_UNTUCKED = {
    "left": {"s0": -0.08, "s1": -1.0, "e0": -1.19, "e1": 1.94, "w0": 0.67, "w1": 1.03, "w2": -0.50},
    "right": {"s0": 0.08, "s1": -1.0, "e0": 1.19, "e1": 1.94, "w0": -0.67, "w1": 1.03, "w2": 0.50},
}


def rated_speeds(robot: str, rated: str, joints) -> dict[str, float]:
    """Joint -> the speed (rad/s) checked against: a KUKA data sheet's for the iiwa, the URDF's for Baxter."""
    import math

    if robot == "kuka_iiwa" and rated != "urdf":
        return {j: math.radians(v) for j, v in zip(KUKA_JOINTS, RATED_SPEED_DEG_S[rated]) if j in joints}
    lim = joint_limits(robot)
    return {j: lim[j].velocity for j in joints if j in lim and lim[j].velocity}


def tip_link(robot: str, joints) -> str:
    """The link whose frame is the end effector: the iiwa's flange, or the driven Baxter arm's gripper."""
    if robot == "kuka_iiwa":
        return "lbr_iiwa_link_7"
    side = "right" if any(j.startswith("right_") for j in joints) else "left"
    return f"{side}_gripper"


def arm_links(robot: str, joints) -> tuple[str, ...]:
    """The links checked for clearance and contacts: the driven arm's (Baxter) or every link (iiwa)."""
    names = [link.get("name") for link in ET.parse(urdf_path(robot)).getroot().iter("link")]
    if robot == "kuka_iiwa":
        return tuple(n for n in names if n != "lbr_iiwa_link_0")
    side = "right" if any(j.startswith("right_") for j in joints) else "left"
    return tuple(n for n in names if n.startswith(side + "_") and n not in (f"{side}_arm_mount", f"{side}_torso_itb"))


@dataclass(frozen=True)
class Visual:
    """A link's visual mesh as its URDF gives it: the file (absolute), its pose in the link frame, scale, colour."""

    link: str
    mesh: str
    xyz: tuple
    rpy: tuple
    scale: tuple
    rgba: tuple | None


@lru_cache(maxsize=None)
def visuals(robot: str) -> tuple[Visual, ...]:
    """Every mesh visual of the robot's URDF (``package://`` resolved against the installed share folder)."""
    path = urdf_path(robot)
    root = ET.parse(path).getroot()
    share = str(path).split("example-robot-data/")[0]
    colours = {m.get("name"): m.find("color").get("rgba") for m in root.findall("material")
               if m.find("color") is not None}
    out = []
    for link in root.findall("link"):
        for v in link.findall("visual"):
            mesh = v.find("geometry/mesh")
            if mesh is None:
                continue
            f = mesh.get("filename")
            f = share + f[len("package://"):] if f.startswith("package://") else str(path.parent / f)
            o = v.find("origin")
            xyz = tuple(float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split())
            rpy = tuple(float(x) for x in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split())
            sc = tuple(float(x) for x in mesh.get("scale", "1 1 1").split())
            mat = v.find("material")
            rgba = None
            if mat is not None:
                c = mat.find("color")
                txt = c.get("rgba") if c is not None else colours.get(mat.get("name"))
                rgba = tuple(float(x) for x in txt.split()) if txt else None
            out.append(Visual(link.get("name"), f, xyz, rpy, sc, rgba))
    return tuple(out)


def visual_links(robot: str) -> tuple[str, ...]:
    return tuple(dict.fromkeys(v.link for v in visuals(robot)))
