"""The human arm's seven angles from a Kinect v2 skeleton, and the forward model they invert.

Letters (paper, Fig. / eqs 4-18) and the Kinect joints we settled on, for the left arm::

    O = HipLeft   A = HipRight   B = ShoulderRight   C = ShoulderLeft   D = ElbowLeft
    E = WristLeft F = HandTipLeft G = ThumbLeft      H = HandLeft

The right arm uses the mirrored joints (HipRight, HipLeft, ShoulderLeft, ShoulderRight, ElbowRight, ...)
and is reflected through the body's sagittal plane (x -> -x) first, so both arms share one set of
formulas and a mirrored movement gives equal angles.

**Body frame** (eqs 4-6): origin O; x along AO (from the right hip to the left hip: the person's left);
y along OC made orthogonal to x (up the trunk); z = x cross y (the person's forward). Every vector below
is expressed in this frame, so the angles do not depend on where the sensor stands.

**Angles** (our reading of eqs 7-18; each is a swing or a twist, measured from references fixed to the
trunk or to the previous segment). With u = CD/|CD| (upper arm), v = DE/|DE| (forearm),
w = EH/|EH| (hand axis) and the vertical y:

* theta1, shoulder azimuth: the angle of u's projection on the horizontal x-z plane, from x towards z,
  ``atan2(u.z, u.x)``. Undefined when u is vertical (special situation 1: the arm hangs straight down or
  points straight up).
* theta2, shoulder elevation: ``atan2(u.y, |u_xz|)``, positive above the horizontal.
* theta3, upper-arm twist: the signed angle, about u, from the reference normal ``n0 = u x y`` (normal
  of the vertical plane through the upper arm) to the elbow plane's normal ``n1 = u x v``. Undefined when
  u is vertical or the arm is stretched (special situation 2: u parallel to v, no elbow plane).
* theta4, elbow flexion: the angle between u and v (0 = stretched).
* theta5, forearm twist: the signed angle, about v, from n1 to the wrist plane's normal ``n2 = v x w``.
  Eq 17 gives X5, the unit vector in the wrist plane (the paper's plane EFH) perpendicular to DE:
  ``X5 = (w - (w.v) v) / |...|``; n2 = v x X5. Undefined when the wrist is straight (w parallel to v).
* theta6, wrist flexion: the angle between v and w.
* theta7, hand twist: the signed angle, about w, from n2 to the hand plane's normal ``n3 = w x EG``
  (wrist, hand and thumb). Undefined when the thumb lies on the hand axis.

F (the hand tip) is not used for the angles: on Kinect v2 it lies nearly on the line EH, so a plane
through E, F and H is ill-defined on real captures; the thumb G is off that line.

**Forward model** (``forward_arm``) is what these definitions imply, built segment by segment:
``u = (cos t2 cos t1, sin t2, cos t2 sin t1)``; n1 = n0 rotated about u by t3; v = cos t4 u +
sin t4 (n1 x u); n2 = n1 rotated about v by t5; w = cos t6 v + sin t6 (n2 x v); n3 = n2 rotated about w
by t7; the thumb direction is n3 x w. It differs from a Denavit-Hartenberg chain of the arm (Table 1's
kind; ``dh_arm``) in where the twists are measured from: in a DH chain theta3 is measured from the x-axis
that theta1 and theta2 carried along, here from the plane through the upper arm and the trunk's vertical.
The two agree only when the chain's first two axes happen to be azimuth then elevation; for the usual
flexion-abduction-rotation shoulder they do not (``tests/test_joint_angles.py`` shows the two theta3 of
one pose). theta2 and theta4 (elevation, elbow flexion) coincide up to offset in both.
"""

from __future__ import annotations

import numpy as np

LEFT = {"O": "HipLeft", "A": "HipRight", "B": "ShoulderRight", "C": "ShoulderLeft", "D": "ElbowLeft",
        "E": "WristLeft", "F": "HandTipLeft", "G": "ThumbLeft", "H": "HandLeft"}
RIGHT = {k: (v.replace("Left", "#").replace("Right", "Left").replace("#", "Right")) for k, v in LEFT.items()}
ANGLES = ("theta1", "theta2", "theta3", "theta4", "theta5", "theta6", "theta7")
#: The angle that each degeneracy leaves undefined (by index): vertical upper arm -> 0 and 2, stretched
#: elbow -> 2, straight wrist -> 4, thumb on the hand axis -> 6.
EPS = 1e-12


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, EPS), n[..., 0]


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _signed(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Signed angle from a to b about axis (a, b perpendicular to axis)."""
    return np.arctan2(_dot(np.cross(a, b), axis), _dot(a, b))


def body_frame(O: np.ndarray, A: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eqs 4-6: rotation (n, 3, 3) whose rows are the body axes x, y, z in camera space, and the
    sine of the angle between AO and OC (small = the frame is ill-defined)."""
    x, _ = _unit(O - A)
    oc = C - O
    y, _ = _unit(oc - _dot(oc, x)[..., None] * x)
    z = np.cross(x, y)
    s = np.linalg.norm(np.cross(x, _unit(oc)[0]), axis=-1)
    return np.stack([x, y, z], axis=-2), s


def to_body(R: np.ndarray, origin: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Points p (n, ..., 3) in camera space -> body frame (n, ..., 3)."""
    d = p - origin[:, None, :] if p.ndim == 3 else p - origin
    return np.einsum("nij,n...j->n...i", R, d) if p.ndim == 3 else np.einsum("nij,nj->ni", R, d)


def arm_angles(points: dict[str, np.ndarray], mirror: bool = False):
    """The seven angles per frame from body-frame points C, D, E, H, G (each (n, 3)).

    Returns (angles (n, 7), conditioning (n, 4)): the sines that measure how well defined the
    degenerate-prone quantities are -- |u_xz| (vertical upper arm), sin theta4 (stretched elbow),
    sin theta6 (straight wrist), and the thumb's distance from the hand axis relative to |EG|.
    ``mirror`` reflects x first (the right arm)."""
    P = {k: (v * np.array([-1.0, 1.0, 1.0]) if mirror else v) for k, v in points.items()}
    u, _ = _unit(P["D"] - P["C"])
    v, _ = _unit(P["E"] - P["D"])
    w, _ = _unit(P["H"] - P["E"])
    g, _ = _unit(P["G"] - P["E"])
    yv = np.broadcast_to(np.array([0.0, 1.0, 0.0]), u.shape)
    horiz = np.hypot(u[..., 0], u[..., 2])
    t1 = np.arctan2(u[..., 2], u[..., 0])
    t2 = np.arctan2(u[..., 1], horiz)
    n0, _ = _unit(np.cross(u, yv))
    n1raw = np.cross(u, v)
    n1, s4 = _unit(n1raw)
    t3 = _signed(n0, n1, u)
    t4 = np.arctan2(s4, _dot(u, v))
    x5raw = w - _dot(w, v)[..., None] * v          # eq 17: X5 in the wrist plane, perpendicular to DE
    x5, s6 = _unit(x5raw)
    n2 = np.cross(v, x5)
    t5 = _signed(n1, n2, v)
    t6 = np.arctan2(s6, _dot(v, w))
    n3, s7 = _unit(np.cross(w, g))
    t7 = _signed(n2, n3, w)
    angles = np.stack([t1, t2, t3, t4, t5, t6, t7], axis=-1)
    return angles, np.stack([horiz, s4, s6, s7], axis=-1)


def _rotate_perp(n: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotate n (perpendicular to axis) about axis by angle (Rodrigues for perpendicular vectors)."""
    return np.cos(angle)[..., None] * n + np.sin(angle)[..., None] * np.cross(axis, n)


def forward_arm(angles: np.ndarray, lengths=(0.28, 0.25, 0.08), thumb=(0.03, 0.04),
                shoulder=(0.0, 0.0, 0.0), mirror: bool = False) -> dict[str, np.ndarray]:
    """Body-frame points C, D, E, H, G, F of an arm with the given angles (n, 7): the model that
    ``arm_angles`` inverts exactly (away from its degeneracies). ``lengths`` = upper arm, forearm,
    wrist-to-hand (m); the thumb sits ``thumb[0]`` along the hand axis and ``thumb[1]`` off it; the
    hand tip F 2.2 x the wrist-to-hand length along the hand axis."""
    a = np.atleast_2d(np.asarray(angles, dtype=np.float64))
    t = [a[:, i] for i in range(7)]
    u = np.stack([np.cos(t[1]) * np.cos(t[0]), np.sin(t[1]), np.cos(t[1]) * np.sin(t[0])], axis=-1)
    yv = np.broadcast_to(np.array([0.0, 1.0, 0.0]), u.shape)
    n0, _ = _unit(np.cross(u, yv))
    n1 = _rotate_perp(n0, u, t[2])
    v = np.cos(t[3])[:, None] * u + np.sin(t[3])[:, None] * np.cross(n1, u)
    n2 = _rotate_perp(n1, v, t[4])
    w = np.cos(t[5])[:, None] * v + np.sin(t[5])[:, None] * np.cross(n2, v)
    n3 = _rotate_perp(n2, w, t[6])
    thumb_dir = np.cross(n3, w)
    C = np.broadcast_to(np.asarray(shoulder, dtype=np.float64), u.shape)
    D = C + lengths[0] * u
    E = D + lengths[1] * v
    H = E + lengths[2] * w
    G = E + thumb[0] * w + thumb[1] * thumb_dir
    F = E + 2.2 * lengths[2] * w
    out = {"C": C, "D": D, "E": E, "H": H, "G": G, "F": F}
    if mirror:
        out = {k: p * np.array([-1.0, 1.0, 1.0]) for k, p in out.items()}
    return out


def dh_arm(q: np.ndarray, lengths=(0.28, 0.25)) -> dict[str, np.ndarray]:
    """A Denavit-Hartenberg-style human arm (the kind of chain of the paper's Table 1) in the body
    frame: shoulder flexion about the body x axis (q1), abduction about the carried z axis (q2), humeral
    rotation about the upper arm (q3), elbow flexion (q4). Returns C, D, E for comparison with the
    geometric angles (``arm_angles``): same pose, different theta3."""
    from stages.robots import axis_angle as rot

    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    # Rest: upper arm hanging down (-y), elbow flexing forward (towards +z) about x.
    R = rot([1, 0, 0], q[:, 0]) @ rot([0, 0, 1], q[:, 1]) @ rot([0, -1, 0], q[:, 2])
    u = R @ np.array([0.0, -1.0, 0.0])
    R4 = R @ rot([1, 0, 0], -q[:, 3])
    v = R4 @ np.array([0.0, -1.0, 0.0])
    C = np.zeros_like(u)
    D = C + lengths[0] * u
    return {"C": C, "D": D, "E": D + lengths[1] * v}


def wrist_continuity(angles: np.ndarray) -> np.ndarray:
    """Recover the sign of theta6 that ``arm_angles`` drops (it measures theta6 in [0, pi]): the wrist
    pose (theta5, theta6, theta7) equals (theta5 + pi, -theta6, theta7 + pi), since flipping the wrist
    plane's normal flips the side the hand bends to and the plane the hand twist is measured from. Frame by
    frame, the representation nearer the previous frame is kept, so a hand axis passing close to the
    forearm's does not make theta5 and theta7 jump by pi.

    Then theta7 is kept continuous modulo pi: Kinect v2 now and then puts the thumb on the other side of
    the hand axis for a stretch of frames (a sustained jump of ~pi, far beyond what a wrist can turn in
    one frame); a step of more than pi/2 is taken as that flip and undone. The first frame fixes the side."""
    out = np.array(angles, dtype=np.float64, copy=True)

    def wrap(x):
        return (x + np.pi) % (2 * np.pi) - np.pi

    for n in range(1, len(out)):
        p = out[n - 1]
        a = out[n]
        b = np.array([a[4] + np.pi, -a[5], a[6] + np.pi])
        da = abs(wrap(a[4] - p[4])) + abs(a[5] - p[5]) + abs(wrap(a[6] - p[6]))
        db = abs(wrap(b[0] - p[4])) + abs(b[1] - p[5]) + abs(wrap(b[2] - p[6]))
        if db < da:
            out[n, 4:7] = b
        if abs(wrap(out[n, 6] - p[6])) > np.pi / 2:
            out[n, 6] += np.pi
    return out
