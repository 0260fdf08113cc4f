"""The PyBullet side of playback: a world (robot, sheet, table, obstacles), IK for the pen, kinematic
clearance queries and the dynamic playback. Only ``stages.playback`` imports this module, inside ``run``;
everything it measures is handed back as numpy arrays (``stages.playback.checks`` judges them).

One ``BulletClient`` per world (DIRECT, no GUI, no shared global state), fixed time step, gravity on,
position control with the URDF's effort limits as the motors' force bounds."""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stages.meshes import cache_dir
from stages.robots import urdf_path


@contextlib.contextmanager
def _quiet():
    """Bullet's URDF importer prints warnings (links without inertial data: Baxter's frames) with C printf,
    into the user's progress lines; they say nothing about the result. Silence file descriptors 1 and 2."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


with _quiet():  # pybullet prints its build time on import
    import pybullet as pb
from pybullet_utils.bullet_client import BulletClient  # noqa: E402

SHARE_MARKER = "example-robot-data/"
VHACD_RESOLUTION = 100_000  # voxels (V-HACD's default); the torso in 7 parts, 0.7 s once


def convex_parts(mesh: Path) -> Path:
    """A collision mesh as nearly convex parts, one OBJ object each (V-HACD, the decomposition PyBullet ships),
    cached beside the recording's meshes, keyed by the file's content and PyBullet's version (written
    atomically). PyBullet collides a mesh as its convex hull, and a COLLADA file only so: Baxter's torso hull
    takes in the space beside the shoulders where the upper arm moves; as parts (a compound of hulls) it
    does not, and the arm can be checked against the torso."""
    raw = mesh.read_bytes()
    key = hashlib.sha256(raw + f"vhacd {pb.getAPIVersion()} {VHACD_RESOLUTION}".encode()).hexdigest()[:32]
    out = cache_dir() / f"{key}-parts.obj"
    if out.is_file():
        return out
    import trimesh

    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="lfd-vhacd-") as tmp:
        src, dst = Path(tmp) / "in.obj", Path(tmp) / "out.obj"
        trimesh.load(mesh, force="mesh").export(src)
        with _quiet():
            pb.vhacd(str(src), str(dst), str(Path(tmp) / "log.txt"), resolution=VHACD_RESOLUTION)
        part = out.with_name(f".{out.name}.tmp-{os.getpid()}")
        try:
            shutil.copyfile(dst, part)
            os.replace(part, out)
        finally:
            part.unlink(missing_ok=True)
    return out


def _collision_urdf(robot: str, folder: Path) -> Path:
    """The robot's URDF without its visual elements (PyBullet never draws in DIRECT mode; Baxter's COLLADA
    visuals cost 1.1 s to parse), with ``package://`` paths made absolute (PyBullet cannot resolve them) and
    COLLADA collision meshes decomposed into convex parts (``convex_parts``)."""
    src = urdf_path(robot)
    if robot == "kuka_iiwa":
        return src
    text = re.sub(r"<visual>.*?</visual>", "", src.read_text(), flags=re.S)
    share = str(src).split(SHARE_MARKER)[0]
    text = text.replace("package://" + SHARE_MARKER, share + SHARE_MARKER)
    text = re.sub(r'filename="([^"]+\.(?:DAE|dae))"', lambda m: f'filename="{convex_parts(Path(m.group(1)))}"', text)
    out = folder / src.name
    out.write_text(text)
    return out


@dataclass
class Measured:
    """One dynamic playback, sampled at every simulation step (m, rad, s)."""

    time: np.ndarray        # (n,)
    q: np.ndarray           # (n, J) simulated joint positions of the driven joints
    q_target: np.ndarray    # (n, J) the commanded positions at those instants
    tip: np.ndarray         # (n, 3) pen tip (end effector) position
    tip_target: np.ndarray  # (n, 3) where it should be
    clearance: np.ndarray   # (m, B) least distance of the arm to each obstacle body, at ``check_time``
    closest_link: list      # (m, B) the arm link nearest each obstacle
    closest_point: np.ndarray  # (m, B, 3) the point of each obstacle nearest the arm (nan beyond 1 m)
    check_time: np.ndarray  # (m,)
    contacts: list          # (time, what, link, other) of every contact of the robot, at check instants
    frames_time: np.ndarray  # (f,) instants of ``frames``
    frames: dict            # link name -> (f, 7) world position and quaternion (x, y, z, w) for the recording
    seconds: float


class World:
    """A robot on a fixed base at the origin and static collision bodies around it."""

    def __init__(self, robot: str, *, time_step: float, bodies=(), park=None, joints=(), gains=(0.3, 1.0),
                 gravity: bool = True):
        with _quiet():  # the client prints "argv[0]=" on connecting
            self.c = BulletClient(connection_mode=pb.DIRECT)
        c = self.c
        c.setTimeStep(time_step)
        c.setGravity(0, 0, -9.81 if gravity else 0.0)
        self.dt = time_step
        with tempfile.TemporaryDirectory(prefix="lfd-urdf-") as tmp:
            flags = pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
            with _quiet():
                self.robot = c.loadURDF(str(_collision_urdf(robot, Path(tmp))), useFixedBase=True, flags=flags)
        self.joint_index, self.link_index, self.limits, self.effort = {}, {}, {}, {}
        for i in range(c.getNumJoints(self.robot)):
            info = c.getJointInfo(self.robot, i)
            name, link = info[1].decode(), info[12].decode()
            self.link_index[link] = i
            if info[2] in (pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC):
                self.joint_index[name] = i
                self.limits[name] = (info[8], info[9])
                self.effort[name] = info[10] if info[10] > 0 else 100.0
        self.base_link = c.getBodyInfo(self.robot)[0].decode()
        self.link_index[self.base_link] = -1
        self.link_name = {i: n for n, i in self.link_index.items()}
        self.joints = tuple(joints)
        self.ji = [self.joint_index[j] for j in self.joints]
        # Joints no channel drives: parked where ``park`` says (else 0), held by position control.
        self.parked = {j: float((park or {}).get(j, 0.0)) for j in self.joint_index if j not in self.joints}
        for j, v in self.parked.items():
            c.resetJointState(self.robot, self.joint_index[j], v)
        self.gains = gains
        self.ignored_pairs = []
        self.bodies = {}
        for b in bodies:  # stages.playback.scene.Solid
            if b.kind == "box":
                shape = c.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.5 * float(s) for s in b.size])
            else:
                shape = c.createCollisionShape(pb.GEOM_SPHERE, radius=float(b.size[0]))
            body = c.createMultiBody(0, shape, basePosition=[float(v) for v in b.center],
                                     baseOrientation=[float(v) for v in b.orientation])
            self.bodies[b.name] = (body, b.obstacle)

    def ignore_overlaps(self, reference: dict, same_arm=(), also=()) -> list:
        """Turn off self-collision between link pairs that touch in ``reference`` (joint -> rad, a pose the real
        robot takes without collision: the overlap is the collision model's, e.g. Baxter's head and torso
        shapes), between any two links of ``same_arm`` (a serial arm whose limits keep its own links apart) and
        the link pairs ``also`` names.
        Returns the pairs turned off."""
        c, r = self.c, self.robot
        saved = {j: c.getJointState(r, i)[0] for j, i in self.joint_index.items()}
        for j, v in reference.items():
            if j in self.joint_index:
                c.resetJointState(r, self.joint_index[j], v)
        c.performCollisionDetection()
        pairs = {tuple(sorted((pt[3], pt[4]))) for pt in c.getContactPoints(r, r)}
        arm = sorted(self.link_index[n] for n in same_arm if n in self.link_index)
        pairs |= {(a, b) for k, a in enumerate(arm) for b in arm[k + 1:]}
        pairs |= {tuple(sorted((self.link_index[a], self.link_index[b]))) for a, b in also
                  if a in self.link_index and b in self.link_index}
        for a, b in sorted(pairs):
            c.setCollisionFilterPair(r, r, a, b, 0)
        for j, v in saved.items():
            c.resetJointState(r, self.joint_index[j], v)
        self.ignored_pairs = sorted((self.link_name[a], self.link_name[b]) for a, b in pairs)
        return self.ignored_pairs

    def close(self) -> None:
        try:
            self.c.disconnect()
        except pb.error:
            pass

    # -- kinematics ---------------------------------------------------------------------------------

    def set_q(self, q) -> None:
        for i, v in zip(self.ji, q):
            self.c.resetJointState(self.robot, i, float(v))

    def link_pose(self, link: str):
        i = self.link_index[link]
        if i < 0:
            pos, orn = self.c.getBasePositionAndOrientation(self.robot)
            return np.asarray(pos), np.asarray(orn)
        s = self.c.getLinkState(self.robot, i, computeForwardKinematics=True)
        return np.asarray(s[4]), np.asarray(s[5])

    def tip(self, link: str, tool: float) -> np.ndarray:
        pos, orn = self.link_pose(link)
        if tool == 0.0:
            return pos
        R = np.asarray(self.c.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return pos + tool * R[:, 2]

    def solve_ik(self, link: str, tool: float, targets: np.ndarray, orientation, rest) -> tuple:
        """Joint positions (n, J) putting the tool tip on each target (n, 3), warm-started point to point
        (each solve starts from the previous one), the null space pulled towards ``rest``; and the residual
        (n,) (m) of each. The tool's axis is the link's z, so the flange target is tip - tool * z."""
        c, r = self.c, self.robot
        lo = [self.limits[j][0] for j in self.joints]
        hi = [self.limits[j][1] for j in self.joints]
        ranges = [h - low for h, low in zip(hi, lo)]
        R = np.asarray(c.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        offset = tool * R[:, 2]
        self.set_q(rest)
        out = np.zeros((len(targets), len(self.joints)))
        err = np.zeros(len(targets))
        ee = self.link_index[link]
        orn = list(orientation)
        for k, x in enumerate(targets):
            goal = list(x - offset)
            for attempt in range(6):
                if k == 0 and attempt == 0:  # the first point: null space pulled towards the rest pose
                    q = c.calculateInverseKinematics(r, ee, goal, orn, lowerLimits=lo, upperLimits=hi,
                                                     jointRanges=ranges, restPoses=list(rest),
                                                     maxNumIterations=200, residualThreshold=1e-6)
                else:  # then plain damped least squares from the last solution: continuous, and exact
                    q = c.calculateInverseKinematics(r, ee, goal, orn, maxNumIterations=50,
                                                     residualThreshold=1e-7)
                q = np.clip(np.asarray(q[:len(self.joints)]), lo, hi)
                self.set_q(q)
                e = float(np.linalg.norm(self.tip(link, tool) - x))
                if e < 1e-5:
                    break
            out[k], err[k] = q, e
        return out, err

    def clearance_now(self, arm_ids, max_distance=1.0):
        """Least distance from the arm's links to each obstacle body (inf beyond max_distance), the links, and
        the points of the bodies where it is reached (nan beyond max_distance)."""
        d, where, on = [], [], []
        for name, (body, obstacle) in self.bodies.items():
            if not obstacle:
                continue
            best, link, point = np.inf, "", (np.nan, np.nan, np.nan)
            for pt in self.c.getClosestPoints(self.robot, body, max_distance):
                if pt[3] in arm_ids and pt[8] < best:
                    best, link, point = pt[8], self.link_name[pt[3]], pt[6]
            d.append(best)
            where.append(link)
            on.append(point)
        return d, where, on

    def kinematic_clearance(self, Q, arm_ids, every: int = 1) -> float:
        """The least arm-to-obstacle distance over joint positions Q (n, J), posed without dynamics."""
        least = np.inf
        for q in Q[::every]:
            self.set_q(q)
            d, _, _ = self.clearance_now(arm_ids, max_distance=0.5)
            if d:
                least = min(least, min(d))
        return least

    # -- dynamics -----------------------------------------------------------------------------------

    def play(self, t_cmd, Q, link: str, tool: float, tip_target_fn, arm_ids, frame_links, *,
             check_every: int, frame_every: int) -> Measured:
        """Track the joint trajectory Q (n, J) sampled at t_cmd (n,) under position control (target position
        linear between samples, target velocity its slope), from rest at Q[0]; measure as it goes."""
        c, r = self.c, self.robot
        t0 = time.perf_counter()
        self.set_q(Q[0])
        for i in self.ji:
            c.resetJointState(r, i, c.getJointState(r, i)[0], 0.0)
        park_idx = [self.joint_index[j] for j in self.parked]
        park_q = list(self.parked.values())
        forces = [self.effort[j] for j in self.joints]
        park_forces = [self.effort[j] for j in self.parked]
        kp, kd = self.gains
        # Step k runs from ts[k] - dt to ts[k]; the state read after it is compared with the target at ts[k].
        # PyBullet's position motor integrates the target velocity over the step from the target position it
        # is given, so that position is the one at the step's start (given the one at its end, the arm leads
        # by v dt: measured, 5 mm on Baxter's shoulder).
        n_steps = int(np.floor((t_cmd[-1] - t_cmd[0]) / self.dt + 1e-9))
        ts = t_cmd[0] + (np.arange(n_steps) + 1) * self.dt
        slope = np.diff(Q, axis=0) / np.diff(t_cmd)[:, None]

        def at(tt):
            seg = np.clip(np.searchsorted(t_cmd, tt, side="right") - 1, 0, len(t_cmd) - 2)
            return Q[seg] + slope[seg] * (tt - t_cmd[seg])[:, None], slope[seg]

        Qt, _ = at(ts)
        Qs, _ = at(ts - self.dt)
        _, Vt = at(ts - 0.5 * self.dt)  # the slope of the segment the step mostly lies in
        J = len(self.joints)
        q_sim = np.zeros((n_steps, J))
        tips = np.zeros((n_steps, 3))
        clear, closest, points, t_check, contacts = [], [], [], [], []
        f_time, frames = [], {name: [] for name in frame_links}
        robot_ids = {self.robot: "robot", **{b: n for n, (b, _) in self.bodies.items()}}
        for k in range(n_steps):
            c.setJointMotorControlArray(r, self.ji, pb.POSITION_CONTROL, targetPositions=list(Qs[k]),
                                        targetVelocities=list(Vt[k]), forces=forces,
                                        positionGains=[kp] * J, velocityGains=[kd] * J)
            if park_idx:
                c.setJointMotorControlArray(r, park_idx, pb.POSITION_CONTROL, targetPositions=park_q,
                                            forces=park_forces)
            c.stepSimulation()
            st = c.getJointStates(r, self.ji)
            q_sim[k] = [s[0] for s in st]
            tips[k] = self.tip(link, tool)
            if k % check_every == 0 or k == n_steps - 1:
                d, w, on = self.clearance_now(arm_ids)
                clear.append(d)
                closest.append(w)
                points.append(on)
                t_check.append(ts[k])
                for pt in c.getContactPoints(r):
                    other = robot_ids.get(pt[2], f"body {pt[2]}")
                    if other == "robot":
                        contacts.append((ts[k], "self", self.link_name[pt[3]], self.link_name[pt[4]], pt[8]))
                    else:
                        contacts.append((ts[k], other, self.link_name[pt[3]], other, pt[8]))
            if k % frame_every == 0 or k == n_steps - 1:
                f_time.append(ts[k])
                for name in frame_links:
                    pos, orn = self.link_pose(name)
                    frames[name].append(np.r_[pos, orn])
        return Measured(time=ts - t_cmd[0], q=q_sim, q_target=Qt, tip=tips, tip_target=tip_target_fn(ts),
                        clearance=np.asarray(clear, dtype=float).reshape(len(t_check), -1), closest_link=closest,
                        closest_point=np.asarray(points, dtype=float).reshape(len(t_check), -1, 3),
                        check_time=np.asarray(t_check) - t_cmd[0], contacts=contacts,
                        frames_time=np.asarray(f_time) - t_cmd[0],
                        frames={n: np.asarray(v) for n, v in frames.items()},
                        seconds=time.perf_counter() - t0)
