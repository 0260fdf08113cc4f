"""Stage ``joint_angles`` (paper section 3.1, eqs 4-18): a Kinect v2 skeleton -> the seven angles of the
human arm -> Baxter's arm joints, within the URDF limits, checked against the robot's kinematics.

Per demo and frame, in this order:

1. tracking (``tracking.fill_gaps``): the arm's joints (hips, shoulders, elbow, wrist, hand, thumb) that
   are not tracked (or only inferred, unless ``trust_inferred``) are interpolated over gaps up to
   ``max_gap_s``; frames in longer gaps, or at either end, are cut;
2. the body frame (eqs 4-6) and the arm's points in it (``geometry``);
3. Savitzky-Golay smoothing of those positions (``tracking.smooth``);
4. the seven angles (``geometry.arm_angles``); an angle whose plane or azimuth is ill-defined in a frame
   (sine below ``degenerate_deg``) is flagged and bridged from the defined frames around it; all angles
   are unwrapped, so nothing jumps by 2 pi;
5. Baxter joints by the geometric mapping or the optimisation (``baxter``), clamped to the URDF limits
   (counted per joint), the ``fixed`` joints held;
6. the retargeting error: PyBullet poses Baxter with those joints; the angle between its upper arm /
   forearm and the person's, per frame (median and 95th percentile in the manifest).

Non-skeleton sources and Cartesian datasets pass through unchanged.
"""

from __future__ import annotations

import time

import numpy as np

from contract.context import track
from contract.errors import ConfigError, InputError
from stages.joint_angles import baxter as bx
from stages.joint_angles.geometry import LEFT, RIGHT, arm_angles, body_frame, to_body, wrist_continuity
from stages.joint_angles.tracking import bridge, fill_gaps, smooth
from stages.schema import JointAnglesParams
from stages.types import ArmAngles, Demo, Demonstrations

POINTS = ("C", "D", "E", "H", "G")
#: conditioning column -> the angles it leaves undefined (geometry.arm_angles' order).
UNDEFINED_BY = {0: (0, 2), 1: (2,), 2: (4,), 3: (6,)}


def _percentiles(e: np.ndarray) -> dict:
    if e.size == 0 or not np.isfinite(e).any():
        return {"median_deg": None, "p95_deg": None}
    d = np.rad2deg(e[np.isfinite(e)])
    return {"median_deg": round(float(np.median(d)), 3), "p95_deg": round(float(np.percentile(d, 95)), 3)}


def _rigid_arm(body: np.ndarray, raw: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Rebuild the chain C -> D -> E -> H with each segment at its median length over the frames where both
    its joints were tracked (interpolating across a gap, or smoothing, shortens a moving bone), keeping
    every segment's direction -- and so every angle -- as it is. The thumb keeps its offset from E."""
    out = body.copy()
    for a, b in ((0, 1), (1, 2), (2, 3)):
        seg = body[:, b] - body[:, a]
        good = ok[:, a] & ok[:, b]
        ref = np.linalg.norm(raw[good, b] - raw[good, a], axis=1) if good.any() else np.linalg.norm(seg, axis=1)
        n = np.linalg.norm(seg, axis=1, keepdims=True)
        out[:, b] = out[:, a] + seg / np.maximum(n, 1e-12) * float(np.median(ref))
    out[:, 4] = out[:, 2] + (body[:, 4] - body[:, 2])
    return out


def arm_of_demo(demos: Demonstrations, d: Demo, params: JointAnglesParams):
    """Steps 1-4 for one demo: kept frames, body frame, smoothed body-frame points, angles, flags."""
    letters = LEFT if params.arm == "left" else RIGHT
    need = ("O", "A") + POINTS
    missing = [letters[k] for k in need if letters[k] not in demos.joints]
    if missing:
        raise InputError(f"{d.source}: the skeleton has no joint(s) {missing}, needed for the {params.arm} arm")
    if d.n_samples < 2:
        raise InputError(f"{d.source}: a capture of {d.n_samples} frame(s); joint angles need at least 2")
    idx = [demos.joints.index(letters[k]) for k in need]
    pos = demos.positions(d)[:, idx]
    state = d.tracking[:, idx] if d.tracking is not None else np.full(pos.shape[:2], 2, np.int8)
    t = np.asarray(d.time, dtype=np.float64)
    ok = (state >= 1) if params.trust_inferred else (state == 2)
    never = [letters[k] for j, k in enumerate(need) if not ok[:, j].any()]
    if never:
        raise InputError(f"{d.source}: joint(s) {never} of the {params.arm} arm are never tracked"
                         f"{'' if params.trust_inferred else ' (inferred samples count as gaps)'}; no angle can be "
                         f"computed")
    filled, keep, counts = fill_gaps(t, pos, state, params.max_gap_s, params.trust_inferred)
    frames = np.flatnonzero(keep)
    if len(frames) < 2:
        raise InputError(f"{d.source}: only {len(frames)} frame(s) left after cutting tracking gaps longer "
                         f"than {params.max_gap_s} s (params.joint_angles.max_gap_s)")
    t, filled = t[frames], filled[frames]
    R, frame_sine = body_frame(filled[:, 0], filled[:, 1], filled[:, 2])
    body = to_body(R, filled[:, 0], filled[:, 2:])
    body = smooth(t, body, params.smoothing_window_s, params.smoothing_order)
    body = _rigid_arm(body, pos[frames, 2:], ok[frames, 2:])
    pts = {k: body[:, i] for i, k in enumerate(POINTS)}
    angles, cond = arm_angles(pts, mirror=(params.arm == "right"))
    angles = wrist_continuity(angles)
    thr = np.sin(np.deg2rad(params.degenerate_deg))
    undefined = np.zeros_like(angles, dtype=bool)
    for c, cols in UNDEFINED_BY.items():
        for a in cols:
            undefined[:, a] |= cond[:, c] < thr
    undefined |= (frame_sine < thr)[:, None]
    degenerate = undefined.copy()
    cont = np.stack([bridge(t, angles[:, a], ~undefined[:, a]) for a in range(7)], axis=1)
    # Tracking glitches (a thumb or hand tip flipping for a frame or two) are outliers against the running
    # median (a Hampel test): flagged and bridged like degenerate frames.
    if params.glitch_deg > 0 and len(t) >= 3:
        win = min(params.glitch_window, len(t) if len(t) % 2 else len(t) - 1)
        from scipy.ndimage import median_filter  # here: a pass-through run never pays for the import

        med = median_filter(cont, size=(win, 1), mode="nearest")
        dev = np.abs((cont - med + np.pi) % (2 * np.pi) - np.pi)
        glitch = (dev > np.deg2rad(params.glitch_deg)) & ~undefined
        undefined |= glitch
        cont = np.stack([bridge(t, angles[:, a], ~undefined[:, a]) for a in range(7)], axis=1)
    else:
        glitch = np.zeros_like(undefined)
    counts["degenerate_body_frames"] = int(np.sum(frame_sine < thr))
    counts["degenerate_frames"] = {f"theta{i + 1}": int(degenerate[:, i].sum()) for i in range(7)}
    counts["glitch_frames"] = {f"theta{i + 1}": int(glitch[:, i].sum()) for i in range(7)}
    return {"time": t, "frames": frames, "angles": cont, "bridged": undefined, "points": body,
            "frame_rotation": R, "frame_origin": filled[:, 0]}, counts


def run(demos: Demonstrations, *, params: JointAnglesParams, space: str, robot: str, ctx=None):
    if demos.kind != "skeleton" or space != "joint":
        why = "not a skeleton" if demos.kind != "skeleton" else "a Cartesian dataset (space = \"cartesian\")"
        return ({"motions": demos, "arm": ArmAngles(False, params.arm, params.method, (), (), ())},
                {"summary": {"applied": False, "reason": f"passed through: {why}"}})
    if robot != "baxter":
        raise ConfigError(f"key 'robot': joint_angles maps a person's arm to Baxter's; got robot = {robot!r} for a "
                          f"skeleton source in joint space (set robot = \"baxter\", or space = \"cartesian\" with "
                          f"channels such as HandRight.x/y/z)", key=("robot",))
    side = params.arm
    fixed = dict(params.fixed)
    lo, hi = bx.limits(side)
    for j, v in fixed.items():
        k = bx.JOINTS.index(j)
        if not lo[k] <= v <= hi[k]:
            raise ConfigError(f"key 'params.joint_angles.fixed.{j}': {v:g} rad is outside Baxter's {side}_{j} limits "
                              f"[{lo[k]:.3f}, {hi[k]:.3f}] rad", key=("params", "joint_angles", "fixed", j))
    t0 = time.perf_counter()
    per, out_demos, per_metrics = [], [], []
    arm = bx.PyBulletArm()
    timing = {"angles": 0.0, "geometric": 0.0, "optimise": 0.0, "check": 0.0}
    try:
        for d in track(ctx, demos.demos, "joint angles"):
            t1 = time.perf_counter()
            a, counts = arm_of_demo(demos, d, params)
            target = bx.human_directions({k: a["points"][:, i] for i, k in enumerate(POINTS)})
            t2 = time.perf_counter()
            q_geo, clamped_geo = bx.clamp(bx.geometric(side, a["angles"]), side, fixed)
            t3 = time.perf_counter()
            q_opt = None
            if params.method == "optimise" or params.compare:
                q_opt = bx.optimise(side, target, q_geo[:1], fixed, hand_weight=params.hand_weight)
            t4 = time.perf_counter()
            q, q_other = (q_geo, q_opt) if params.method == "geometric" else (q_opt, q_geo)
            # frames at a joint limit: the geometric mapping's clamps, or where the bounded optimisation
            # ended on a bound (it never leaves the limits, so it has nothing to clamp)
            clamped = clamped_geo if params.method == "geometric" else bx.at_limit(q_opt, side, fixed)
            eu, ef = bx.retargeting_error(arm, side, q, target)
            if q_other is not None:
                ou, of = bx.retargeting_error(arm, side, q_other, target)
            else:
                q_other = np.full_like(q, np.nan)
                ou = of = np.full(len(q), np.nan)
            t5 = time.perf_counter()
            for k, dt in zip(timing, (t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
                timing[k] += dt
            per.append({**a, "q": q, "q_other": q_other, "clamped": clamped, "error_upper": eu, "error_fore": ef,
                        "other_error_upper": ou, "other_error_fore": of})
            stats = dict(d.stats)
            stats.update(joint_angles={**counts, "frames": int(len(q))})
            out_demos.append(Demo(name=d.name, source=d.source, time=a["time"], values=q, tracking=None,
                                  stats=stats))
            jumps = np.abs(np.diff(a["angles"], axis=0))
            flagged = a["bridged"][1:] | a["bridged"][:-1]
            per_metrics.append({
                "name": d.name, "frames_in": d.n_samples, "frames_out": int(len(q)), **counts,
                "bridged_frames": {f"theta{i + 1}": int(a["bridged"][:, i].sum()) for i in range(7)},
                "clamped_frames": {bx.names(side)[i]: int(clamped[:, i].sum()) for i in range(7)},
                "frames_with_a_clamp": int(clamped.any(axis=1).sum()),
                "max_unflagged_jump_deg": round(float(np.rad2deg(np.max(np.where(flagged, 0.0, jumps)))), 3)
                if len(jumps) else 0.0,
                "retargeting_error": {
                    params.method: {"upper_arm": _percentiles(eu), "forearm": _percentiles(ef)},
                    **({("optimise" if params.method == "geometric" else "geometric"):
                        {"upper_arm": _percentiles(ou), "forearm": _percentiles(of)}}
                       if np.isfinite(ou).any() else {}),
                },
            })
    finally:
        arm.close()
    elapsed = time.perf_counter() - t0
    frames = sum(len(p["time"]) for p in per)
    joints = bx.names(side)
    motions = Demonstrations(kind="joint", channels=joints, units=("rad",) * 7, demos=tuple(out_demos))
    allp = {k: np.concatenate([p[k] for p in per]) for k in ("error_upper", "error_fore", "other_error_upper",
                                                               "other_error_fore")}
    other = "optimise" if params.method == "geometric" else "geometric"
    m = bx.geometric_map(side)
    summary = {
        "applied": True, "arm": side, "method": params.method, "demos": len(per), "frames": frames,
        "frames_bridged": int(sum(p["bridged"].any(axis=1).sum() for p in per)),
        "frames_clamped": sum(pm["frames_with_a_clamp"] for pm in per_metrics),
        "frames_interpolated": sum(pm["frames_interpolated"] for pm in per_metrics),
        "frames_cut": sum(pm["frames_cut"] for pm in per_metrics),
        "retargeting_error": {
            params.method: {"upper_arm": _percentiles(allp["error_upper"]),
                            "forearm": _percentiles(allp["error_fore"])},
            **({other: {"upper_arm": _percentiles(allp["other_error_upper"]),
                        "forearm": _percentiles(allp["other_error_fore"])}} if q_opt is not None else {}),
        },
        "seconds_per_1000_frames": {k: round(v * 1000 / max(frames, 1), 4) for k, v in timing.items()}
        | {"total": round(elapsed * 1000 / max(frames, 1), 4)},
    }
    mapping = {"joints": list(joints), "sign": m["sign"].tolist(),
               "offset_rad": np.round(m["q_ref"] - m["sign"] * m["theta_ref"], 6).tolist(),
               "fixed": fixed}
    arm_out = ArmAngles(True, side, params.method, tuple(d.name for d in out_demos), joints, tuple(per))
    return {"motions": motions, "arm": arm_out}, {"summary": summary, "demos": per_metrics, "mapping": mapping}
