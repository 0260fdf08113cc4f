"""Human arm angles -> Baxter arm joints (s0, s1, e0, e1, w0, w1, w2), and the check against the robot's
own kinematics.

**Frames.** The body frame is x left, y up, z forward; Baxter's torso frame is x forward, y left, z up,
so a body-frame direction (bx, by, bz) is (bz, bx, by) in the torso frame.

**Geometric mapping** (the paper's method). Baxter's joints play the roles of the seven angles: s0
turns the arm about the vertical (theta1, azimuth), s1 raises it (theta2), e0 twists the upper arm
(theta3), e1 bends the elbow (theta4), w0 twists the forearm (theta5), w1 bends the wrist (theta6), w2
twists the hand (theta7). Offsets and signs are not typed in: they are measured on the robot itself.
The same angle formulas (``geometry.arm_angles``) are applied to an ideal skeleton of Baxter's arm
(``robot_points``: segments along the e0, w0 and w2 axes) in a reference pose ``Q_REF``;
``q = Q_REF + sign * (theta - theta(Q_REF))`` with ``sign = sign(d theta_i / d q_i)`` there. For the
left arm this gives s0 = pi/4 - theta1 (the arm mount is turned 45 degrees), s1 = -theta2, e0 = theta3 + pi,
e1 = theta4, w0 = theta5, w1 = theta6, w2 = theta7 (the right arm: mirrored signs of s0, e0, w0, w2);
``geometric_map`` reports them. Within the limits the mapping is exact for the segment directions; what it
loses is clamping (Baxter cannot lower its arm straight down: s1 <= 1.047) and the fixed joints.

**Check** (needs no belief in the mapping): Baxter is posed with the mapped angles by PyBullet in DIRECT
mode from its URDF, and the directions of its upper arm (the e0 axis) and forearm (the w0 axis) in
the torso frame are compared with the person's, frame by frame.

**Optimisation** (beyond the paper): per frame, the joints within the URDF limits that best match the
person's upper-arm, forearm and hand directions and hand plane (least squares on unit-vector
differences, hand terms down-weighted for Kinect's noisy hand joints), warm-started from the previous
frame and pulled weakly towards it.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from functools import lru_cache

import numpy as np

from stages.joint_angles.geometry import arm_angles
from stages.robots import chain, joint_limits, urdf_path

JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
Q_REF = np.array([0.0, -0.3, 0.3, 1.2, 0.3, 1.0, 0.3])
THUMB = (0.03, 0.04)
SEGMENTS = (0.37, 0.37, 0.23)  # upper arm, forearm, wrist to hand (m), as in the URDF
#: Links whose z axis is the upper arm, the forearm, the hand.
AXIS_LINKS = ("upper_elbow", "upper_forearm", "wrist")


def names(side: str) -> tuple[str, ...]:
    return tuple(f"{side}_{j}" for j in JOINTS)


def torso_to_body(p: np.ndarray) -> np.ndarray:
    return np.stack([p[..., 1], p[..., 2], p[..., 0]], axis=-1)


def body_to_torso(p: np.ndarray) -> np.ndarray:
    return np.stack([p[..., 2], p[..., 0], p[..., 1]], axis=-1)


def _chain(side: str):
    return chain("baxter", "torso", f"{side}_hand_link")


def robot_points(side: str, q: np.ndarray) -> dict[str, np.ndarray]:
    """Torso-frame points of an ideal skeleton of the arm: its segments are the long axes of Baxter's
    links -- the e0 axis (upper arm), the w0 axis (forearm) and the w2 axis (hand) -- which the 69 mm
    and 10 mm offsets between Baxter's joints do not tilt (a line from the s1 joint to the e1 joint would
    turn with e0). C at the s1 joint, then D, E, H along those axes with Baxter's segment lengths, G off
    the hand axis along the hand link's x axis (the 'thumb')."""
    f = _chain(side).fk(q)
    C = f[f"{side}_lower_shoulder"][1]
    a_up = f[f"{side}_upper_elbow"][0][..., :, 2]
    a_fore = f[f"{side}_upper_forearm"][0][..., :, 2]
    a_hand = f[f"{side}_wrist"][0][..., :, 2]
    Rh = f[f"{side}_hand_link"][0]
    D = C + SEGMENTS[0] * a_up
    E = D + SEGMENTS[1] * a_fore
    H = E + SEGMENTS[2] * a_hand
    G = E + THUMB[0] * a_hand + THUMB[1] * Rh[..., :, 0]
    return {"C": C, "D": D, "E": E, "H": H, "G": G}


def robot_angles(side: str, q: np.ndarray) -> np.ndarray:
    """The seven geometric angles of Baxter's own arm posed at q (the human formulas on its links)."""
    pts = {k: torso_to_body(v) for k, v in robot_points(side, np.atleast_2d(q)).items()}
    return arm_angles(pts, mirror=(side == "right"))[0]


@lru_cache(maxsize=None)
def geometric_map(side: str) -> dict:
    """Offsets and signs of the linear per-joint mapping, measured on the robot (see the module doc)."""
    q_ref = Q_REF * (np.array([-1, 1, -1, 1, -1, 1, -1]) if side == "right" else 1.0)
    t_ref = robot_angles(side, q_ref)[0]
    sign = np.zeros(7)
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = 1e-4
        d = robot_angles(side, q_ref + dq)[0][i] - t_ref[i]
        d = (d + np.pi) % (2 * np.pi) - np.pi
        sign[i] = np.sign(d)
    return {"q_ref": q_ref, "theta_ref": t_ref, "sign": sign}


def limits(side: str) -> tuple[np.ndarray, np.ndarray]:
    lim = joint_limits("baxter")
    n = names(side)
    return np.array([lim[j].lower for j in n]), np.array([lim[j].upper for j in n])


def geometric(side: str, angles: np.ndarray) -> np.ndarray:
    """Unclamped joint values (n, 7) from continuous (unwrapped) human angles (n, 7)."""
    m = geometric_map(side)
    d = angles - m["theta_ref"]
    # One 2 pi shift per joint and demo (never per frame: that would make jumps) brings the median
    # difference into (-pi, pi].
    k = np.round(np.median(d, axis=0) / (2 * np.pi))
    return m["q_ref"] + m["sign"] * (d - 2 * np.pi * k)


def clamp(q: np.ndarray, side: str, fixed: dict[str, float]):
    """Clamp to the URDF limits and hold the fixed joints. Returns (q, clamped mask (n, 7))."""
    lo, hi = limits(side)
    out = np.clip(q, lo, hi)
    clamped = (q < lo) | (q > hi)
    for j, val in fixed.items():
        i = JOINTS.index(j)
        out[:, i] = val
        clamped[:, i] = False
    return out, clamped


def at_limit(q: np.ndarray, side: str, fixed: dict[str, float], tol: float = 1e-4):
    """(n, 7) mask of joints within ``tol`` rad of a URDF limit (fixed joints excluded)."""
    lo, hi = limits(side)
    mask = (q <= lo + tol) | (q >= hi - tol)
    for j in fixed:
        mask[:, JOINTS.index(j)] = False
    return mask


def _dirs(pts: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    def unit(v):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    w = unit(pts["H"] - pts["E"])
    g = pts["G"] - pts["E"]
    return {"upper": unit(pts["D"] - pts["C"]), "fore": unit(pts["E"] - pts["D"]), "hand": w,
            "normal": unit(np.cross(w, g))}


def human_directions(points_body: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The person's segment directions, turned into Baxter's torso frame."""
    return {k: body_to_torso(v) for k, v in _dirs(points_body).items()}


def optimise(side: str, target: dict[str, np.ndarray], q0: np.ndarray, fixed: dict[str, float],
             hand_weight: float = 0.3, smooth_weight: float = 0.05) -> np.ndarray:
    """Per frame least squares (scipy, bounded trust region) warm-started from the previous frame."""
    from scipy.optimize import least_squares

    lo, hi = limits(side)
    free = [i for i, j in enumerate(JOINTS) if j not in fixed]
    base = np.array(q0[0], dtype=np.float64)
    for j, val in fixed.items():
        base[JOINTS.index(j)] = val
    out = np.empty((len(target["upper"]), 7))
    prev = np.clip(base, lo, hi)

    for n in range(len(out)):
        tgt = {k: v[n] for k, v in target.items()}

        def residuals(X, prev=prev, tgt=tgt):  # X (m, n_free) -> (m, 12 + n_free): one vectorised FK for all m
            Q = np.repeat(prev[None], len(X), axis=0)
            Q[:, free] = X
            d = _dirs(robot_points(side, Q))
            return np.concatenate([d["upper"] - tgt["upper"], d["fore"] - tgt["fore"],
                                   hand_weight * (d["hand"] - tgt["hand"]),
                                   hand_weight * (d["normal"] - tgt["normal"]),
                                   smooth_weight * (X - prev[free])], axis=1)

        def residual(x):
            return residuals(x[None])[0]

        def jac(x):  # forward differences, all columns in one FK call
            h = 1e-6
            X = np.vstack([x, x + h * np.eye(len(x))])
            r = residuals(X)
            return ((r[1:] - r[0]) / h).T

        x0 = np.clip(prev[free], lo[free] + 1e-9, hi[free] - 1e-9)
        res = least_squares(residual, x0, jac=jac, bounds=(lo[free], hi[free]), method="trf", xtol=1e-6, ftol=1e-6,
                            max_nfev=100)
        prev = prev.copy()
        prev[free] = res.x
        out[n] = prev
    return out


@contextmanager
def _quiet():
    """Silence what PyBullet's C code prints on import and URDF load (build time, missing inertials)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for f in (*saved, null):
            os.close(f)


class PyBulletArm:
    """Baxter loaded in PyBullet DIRECT mode from its URDF (meshes found via the package's share folder)."""

    def __init__(self):
        with _quiet():
            self._load()

    def _load(self):
        import pybullet as pb

        self.pb = pb
        self.client = pb.connect(pb.DIRECT)
        path = urdf_path("baxter")
        share = path.parents[3]  # .../share/example-robot-data/robots
        pb.setAdditionalSearchPath(str(share), physicsClientId=self.client)
        pb.setAdditionalSearchPath(str(path.parents[1]), physicsClientId=self.client)
        flags = pb.URDF_IGNORE_VISUAL_SHAPES | pb.URDF_IGNORE_COLLISION_SHAPES
        self.body = pb.loadURDF(str(path), useFixedBase=True, flags=flags,
                                physicsClientId=self.client)
        self.joint = {}
        self.link = {}
        for i in range(pb.getNumJoints(self.body, physicsClientId=self.client)):
            info = pb.getJointInfo(self.body, i, physicsClientId=self.client)
            self.joint[info[1].decode()] = i
            self.link[info[12].decode()] = i

    def axes(self, side: str, q: np.ndarray, links) -> np.ndarray:
        """World (= torso: the base is fixed at the origin) z axes (n, len(links), 3) of link frames."""
        pb, c = self.pb, self.client
        jid = [self.joint[n] for n in names(side)]
        lid = [self.link[n] for n in links]
        out = np.empty((len(q), len(links), 3))
        for n, qn in enumerate(np.asarray(q)):
            for j, v in zip(jid, qn):
                pb.resetJointState(self.body, j, float(v), physicsClientId=c)
            for k, li in enumerate(lid):
                quat = pb.getLinkState(self.body, li, computeForwardKinematics=True, physicsClientId=c)[5]
                out[n, k] = np.asarray(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)[:, 2]
        return out

    def close(self):
        self.pb.disconnect(physicsClientId=self.client)


def retargeting_error(arm: PyBulletArm, side: str, q: np.ndarray, target: dict[str, np.ndarray]):
    """Per frame angle (rad) between Baxter's upper arm / forearm (the e0 / w0 axes, posed by PyBullet)
    and the person's."""
    a = arm.axes(side, q, [f"{side}_{AXIS_LINKS[0]}", f"{side}_{AXIS_LINKS[1]}"])

    def ang(x, y):
        return np.arccos(np.clip(np.sum(x * y, axis=-1), -1.0, 1.0))

    return ang(a[:, 0], target["upper"]), ang(a[:, 1], target["fore"])
