"""A robot drawn in a recording with its URDF's visual meshes (``stages.meshes``), posed per frame: the link
frames come from a simulation (playback) or from the URDF's forward kinematics here (joint_angles, no
PyBullet). Links whose frames never move are logged once under ``still`` and shared by every view."""

from __future__ import annotations

import numpy as np
import rerun as rr
from scipy.spatial.transform import Rotation

from stages import robots
from stages.meshes import asset


def _rpy_quat(rpy):
    """A URDF origin's roll, pitch, yaw (fixed axes x, y, z) as a quaternion (x, y, z, w)."""
    return Rotation.from_euler("xyz", rpy).as_quat()


def link_names(robot: str) -> list[str]:
    """The links that carry a visual mesh, in URDF order."""
    return list(dict.fromkeys(v.link for v in robots.visuals(robot)))


def meshes(rec, root: str, robot: str, links, keep: float = 1.0) -> None:
    """Each of ``links``' visual meshes, static, under ``root/<link>/visual_k`` (at its URDF origin)."""
    for k, v in enumerate(robots.visuals(robot)):
        if v.link not in links:
            continue
        data, media = asset(v.mesh, keep)
        path = f"{root}/{v.link}/visual_{k}"
        rec.log(path, rr.Transform3D(translation=v.xyz, quaternion=rr.Quaternion(xyzw=_rpy_quat(v.rpy)),
                                     scale=v.scale), static=True)
        color = None if v.rgba is None else [int(255 * c) for c in v.rgba]
        rec.log(path, rr.Asset3D(contents=data, media_type=media,
                                 albedo_factor=color if media != "model/gltf-binary" else None), static=True)


def pose(rec, root: str, frames: dict, times=None) -> None:
    """Link frames ``{link: (n, 7) position + quaternion (x, y, z, w)}``: per frame on ``times`` (a TimeColumn),
    or, without times, one static pose (each a (7,) array)."""
    for link, f in frames.items():
        if times is None:
            rec.log(f"{root}/{link}", rr.Transform3D(translation=f[:3], quaternion=rr.Quaternion(xyzw=f[3:7])),
                    static=True)
        else:
            rec.send_columns(f"{root}/{link}", indexes=[times],
                             columns=rr.Transform3D.columns(translation=f[:, :3], quaternion=f[:, 3:7]))


def fk_frames(robot: str, base: str, links, joints: dict, n: int) -> dict[str, np.ndarray]:
    """Frames (n, 7) of ``links`` in ``base`` from joint values ``{joint: (n,) or scalar}`` (others at 0) by the
    URDF's forward kinematics."""
    out = {}
    for link in links:
        ch = robots.chain(robot, base, link)
        movable = [j for j, t in zip(ch.names, ch.types) if t != "fixed"]
        q = np.stack([np.broadcast_to(np.asarray(joints.get(j, 0.0), dtype=float), (n,)) for j in movable],
                     axis=-1) if movable else np.zeros((n, 0))
        R, p = ch.fk(q)[link]
        out[link] = np.concatenate([p, Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat().reshape(n, 4)], axis=1)
    return out
