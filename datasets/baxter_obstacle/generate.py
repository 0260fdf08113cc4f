"""GENERATED DATA: writes demo_1.csv .. demo_6.csv, Kinect v2 captures (Microsoft KinectReader CSV layout) of
a person guiding Baxter's left arm over an obstacle (the paper's section 4.1 experiment). No such Kinect
recording is public, so the person is the human arm model that ``stages.joint_angles`` inverts
(``geometry.forward_arm``), standing 2 m in front of the sensor, moving the left hand from the left side,
up over an obstacle and down on the other side.

Every demonstration differs in duration (3.4-4.6 s), timing (a warped minimum-jerk phase), amplitude (the
lift over the obstacle, +-12 %) and start; Kinect-like defects are added: 6 mm Gaussian jitter on every
joint (12 mm on hand, hand tip and thumb), dropped frames (~3 %, some in pairs), runs of 2-6 frames where the
wrist, hand or thumb is only *inferred* (state 1, with 3 cm extra error), timestamp jitter of +-1 ms.

Run ``python datasets/baxter_obstacle/generate.py`` to regenerate (deterministic: seed 2018).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from stages.ingest.readers import write_kinect_csv  # noqa: E402
from stages.joint_angles.geometry import forward_arm  # noqa: E402
from stages.types import INFERRED, KINECT_JOINTS, TRACKED  # noqa: E402

RATE = 30.0
#: The person's body in a frame at SpineBase: x left, y up, z forward (m).
BODY = {
    "SpineBase": (0, 0, 0), "SpineMid": (0, 0.25, 0), "SpineShoulder": (0, 0.48, 0), "Neck": (0, 0.55, 0),
    "Head": (0, 0.70, 0.02), "ShoulderLeft": (0.18, 0.45, 0), "ShoulderRight": (-0.18, 0.45, 0),
    "HipLeft": (0.09, -0.02, 0), "HipRight": (-0.09, -0.02, 0), "KneeLeft": (0.09, -0.45, 0.02),
    "KneeRight": (-0.09, -0.45, 0.02), "AnkleLeft": (0.09, -0.85, 0), "AnkleRight": (-0.09, -0.85, 0),
    "FootLeft": (0.09, -0.90, 0.10), "FootRight": (-0.09, -0.90, 0.10), "ElbowRight": (-0.20, 0.17, 0),
    "WristRight": (-0.21, -0.08, 0.02), "HandRight": (-0.21, -0.16, 0.03), "HandTipRight": (-0.21, -0.24, 0.03),
    "ThumbRight": (-0.19, -0.13, 0.06),
}
ARM = {"D": "ElbowLeft", "E": "WristLeft", "H": "HandLeft", "F": "HandTipLeft", "G": "ThumbLeft"}


def min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def arm_motion(s: np.ndarray, lift: float, reach: float) -> np.ndarray:
    """The seven angles along the phase s in [0, 1]: the hand sweeps from the left to the front
    (theta1 from 0.35 to 0.85 rad), rises over the obstacle (shoulder elevation and elbow) and comes down.
    (An earlier sweep to 1.75 rad, across the body, drove Baxter's left elbow into its torso: playback found it.)"""
    bump = np.sin(np.pi * s) ** 2
    return np.stack([
        0.35 + 0.50 * s,                       # theta1: azimuth, left -> front
        -0.75 + lift * bump,                   # theta2: elevation, lifted over the obstacle
        0.40 + 0.30 * s,                       # theta3: upper-arm twist
        1.30 - reach * bump,                   # theta4: elbow opens while reaching over
        0.60 - 0.20 * s,                       # theta5: forearm twist
        0.45 + 0.15 * bump,                    # theta6: wrist flexion
        0.30 + 0.10 * s,                       # theta7: hand twist
    ], axis=1)


def demonstration(rng: np.random.Generator):
    duration = rng.uniform(3.4, 4.6)
    n = int(duration * RATE) + 1
    t = np.arange(n) / RATE
    gamma = rng.uniform(0.8, 1.25)                      # timing: some operators slow down late, some early
    s = min_jerk((t / duration) ** gamma)
    ang = arm_motion(s, lift=0.95 * rng.uniform(0.88, 1.12), reach=0.55 * rng.uniform(0.88, 1.12))
    ang[:, 0] += rng.normal(0, 0.04)
    sway = 0.01 * np.sin(2 * np.pi * t / rng.uniform(2.5, 4.0))[:, None] * np.array([1.0, 0.0, 0.3])
    pos = np.zeros((n, 25, 3))
    for j, p in BODY.items():
        pos[:, KINECT_JOINTS.index(j)] = np.asarray(p) + sway
    arm = forward_arm(ang, lengths=(0.29, 0.26, 0.08), shoulder=np.asarray(BODY["ShoulderLeft"]))
    for k, j in ARM.items():
        pos[:, KINECT_JOINTS.index(j)] = arm[k] + sway
    pos[:, KINECT_JOINTS.index("ShoulderLeft")] = np.asarray(BODY["ShoulderLeft"]) + sway
    state = np.full((n, 25), TRACKED, np.int8)
    hand = [KINECT_JOINTS.index(j) for j in ("HandLeft", "HandTipLeft", "ThumbLeft", "HandRight",
                                                "HandTipRight", "ThumbRight")]
    noise = rng.normal(0, 0.006, pos.shape)
    noise[:, hand] = rng.normal(0, 0.012, (n, len(hand), 3))
    pos += noise
    for _ in range(rng.integers(2, 5)):                 # inferred runs on the wrist, hand or thumb
        j = KINECT_JOINTS.index(rng.choice(["WristLeft", "HandLeft", "ThumbLeft"]))
        a = int(rng.integers(5, n - 10))
        b = a + int(rng.integers(2, 7))
        state[a:b, j] = INFERRED
        pos[a:b, j] += rng.normal(0, 0.03, (b - a, 3))
    keep = np.ones(n, bool)                             # dropped frames, now and then in pairs
    for a in rng.choice(np.arange(3, n - 3), size=max(1, int(0.03 * n)), replace=False):
        keep[a:a + int(rng.integers(1, 3))] = False
    t = t + rng.uniform(-1e-3, 1e-3, n)
    # Camera space: the sensor 2 m in front of the person, facing them (x = the person's right, z away).
    cam = np.stack([-pos[..., 0], pos[..., 1] + 0.1, 2.0 - pos[..., 2]], axis=-1)
    return t[keep] - t[keep][0], cam[keep], state[keep]


def main(out: Path = HERE) -> None:
    rng = np.random.default_rng(2018)
    for k in range(1, 7):
        t, cam, state = demonstration(rng)
        data = write_kinect_csv(t, cam, state, start_ticks=int(rng.integers(10**11, 10**12)))
        (Path(out) / f"demo_{k}.csv").write_bytes(data)
        print(f"demo_{k}.csv: {len(t)} frames, {t[-1]:.2f} s")


if __name__ == "__main__":
    main()
