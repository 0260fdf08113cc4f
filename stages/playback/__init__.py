"""Stage ``playback``: every scenario's movement played on the robot in PyBullet and judged.

- KUKA iiwa, Cartesian datasets: the drawing is placed on its sheet (``[plane]``, or the scenario's ``plane``:
  ``stages.playback.scene``), a pen of ``pen_length`` on the flange held normal to the sheet, joint positions by
  PyBullet's IK warm-started point to point with the null space pulled to a rest pose; then a dynamic playback
  tracks them. Joint-space datasets (the hand-guided iiwa 14 recordings) are played as recorded, on the iiwa 7
  model of ``pybullet_data``: the iiwa 14 R820 has other link lengths, masses and axis speeds, so its joint
  values pose a differently sized arm here (joint tracking and limits are meaningful, the Cartesian path is the
  iiwa 7's) and its speeds are checked against the iiwa 14's data sheet when ``rated = "iiwa14_r820"``.
- Baxter: the driven arm's joint trajectory from ``dmp``; the other arm and the head parked (``park``, default
  Rethink's untucked pose); the dataset's bodies (table, obstacle) as collision bodies. A scenario with ``widen``
  and no ``amplitude`` gets the smallest amplitude factor whose movement clears every obstacle body by
  ``clearance`` (+ 2 mm for tracking), found by bisection on the arm's forward kinematics in PyBullet.

Measured per scenario (``stages.playback.checks``): IK residual, joint position and speed limits, self-collisions
and contacts, clearance of every arm link to each obstacle, pen-tip (end-effector) tracking error in the plane
and normal to it, pen contact with the sheet; a verdict with the first failed check, and the seconds spent."""

from __future__ import annotations

import time

import numpy as np

from contract.context import track
from contract.errors import ConfigError
from stages import robots
from stages.playback import checks as ck
from stages.playback.scene import Solid, placement, quaternion
from stages.schema import Plane, PlaybackParams
from stages.types import DmpResult, PlaybackResult

#: The iiwa's rest pose for IK's null space: elbow up, wrist over the table (rad, A1..A7).
IIWA_REST = (0.0, 0.6, 0.0, -1.5, 0.0, 1.0, 0.0)
#: Where a Cartesian dataset without a [plane] is drawn: an A4 sheet on the table in front of the iiwa, filled.
DEFAULT_SHEET = Plane(origin=(0.55, 0.0, 0.20), x_axis=(0.0, 1.0, 0.0), scale="fit")
WIDEN_MARGIN = 0.002  # m added to the clearance the widening search aims at (tracking lags the command)
TOUCH = 5e-4  # m: closer than this is a contact (PyBullet reports points within its contact margin, ~1 cm)


def _park(robot: str, joints, params: PlaybackParams) -> dict:
    park = {}
    if robot == "baxter":
        for side, pose in robots.BAXTER_UNTUCKED.items():
            park.update({f"{side}_{k}": v for k, v in pose.items()})
    park.update(params.park)
    return {k: v for k, v in park.items() if k not in joints}


def _reference_pose(robot: str) -> dict:
    """A pose the real robot takes without touching itself: Baxter untucked, the iiwa at its IK rest pose."""
    if robot == "baxter":
        return {f"{side}_{k}": v for side, pose in robots.BAXTER_UNTUCKED.items() for k, v in pose.items()}
    return dict(zip(robots.KUKA_JOINTS, IIWA_REST))


def _joints(robot: str, channels, space: str):
    """Channel index -> robot joint for a joint-space dataset; unknown channels are reported, not played."""
    limits = robots.joint_limits(robot)
    if space == "cartesian":
        return robots.KUKA_JOINTS, None, []
    idx = [k for k, c in enumerate(channels) if c in limits]
    skipped = [c for c in channels if c not in limits]
    if not idx:
        raise ConfigError(f"playback: none of the channels {list(channels)} is a joint of {robot}'s URDF "
                          f"(joints: {', '.join(sorted(limits))})", key=("channels",))
    return tuple(channels[k] for k in idx), idx, skipped


def _figures(t, err_vec, placement_, keep, measured, Qv, Qa, joints, rated, ik_err):
    """Numbers a user compares across scenarios (SI units)."""
    e = np.linalg.norm(err_vec, axis=1)
    f = {"duration_s": float(t[-1]), "tip_rmse_m": float(np.sqrt(np.mean(e[keep] ** 2))),
         "tip_max_m": float(e[keep].max())}
    if placement_ is not None:
        u = err_vec @ np.stack([placement_.ex, placement_.ey], axis=1)
        w = err_vec @ placement_.n
        f.update({"tip_rmse_in_plane_m": float(np.sqrt(np.mean(np.sum(u[keep] ** 2, axis=1)))),
                  "tip_max_in_plane_m": float(np.linalg.norm(u[keep], axis=1).max()),
                  "tip_rmse_normal_m": float(np.sqrt(np.mean(w[keep] ** 2))),
                  "tip_max_normal_m": float(np.abs(w[keep]).max())})
    jerr = np.abs(measured.q - measured.q_target)
    f["joint_rmse_rad"] = float(np.sqrt(np.mean(jerr ** 2)))
    f["joint_max_error_rad"] = float(jerr.max())
    f["max_joint_speed_rad_s"] = {j: float(np.abs(Qv[:, k]).max()) for k, j in enumerate(joints)}
    f["speed_over_rated"] = {j: float(np.abs(Qv[:, k]).max() / rated[j]) for k, j in enumerate(joints) if j in rated}
    f["max_joint_acceleration_rad_s2"] = {j: float(np.abs(Qa[:, k]).max()) for k, j in enumerate(joints)}
    if ik_err is not None:
        f["ik_max_error_m"] = float(ik_err.max())
    return f


def run(dmp: DmpResult, *, params: PlaybackParams, scenarios: tuple, space: str, robot: str, plane, bodies,
        ctx=None):
    from stages.playback import sim  # PyBullet: imported only when a playback runs

    rollouts = {r.name: r for r in dmp.rollouts}
    reference = dmp.rollouts[0]
    if not scenarios:
        return {"playback": PlaybackResult(robot=robot, arrays=(), info=())}, {
            "summary": {"scenarios": 0, "met": 0, "robot": robot}, "scenarios": {}, "warnings": []}
    if space == "cartesian" and robot != "kuka_iiwa":
        raise ConfigError("playback: Cartesian datasets are drawn by the KUKA iiwa; Baxter plays joint-space "
                          "datasets (set robot = \"kuka_iiwa\", or space = \"joint\")", key=("robot",))
    joints, idx, skipped = _joints(robot, dmp.channels, space)
    limits = {j: robots.joint_limits(robot)[j] for j in joints}
    rated = robots.rated_speeds(robot, params.rated, joints)
    tip_link = robots.tip_link(robot, joints)
    tool = params.pen_length if (robot == "kuka_iiwa" and space == "cartesian") else 0.0
    arm = robots.arm_links(robot, joints)
    park = _park(robot, joints, params)
    warnings = []
    if skipped:
        warnings.append(f"channels not played (no joint of that name in {robot}'s URDF): {', '.join(skipped)}")
    arrays, info = [], []
    totals = {"ik_s": 0.0, "simulation_s": 0.0, "search_s": 0.0}
    for i, sc in track(ctx, list(enumerate(scenarios)), "playback", len(scenarios)):
        if sc.name not in rollouts:
            raise ConfigError(f"playback: no dmp rollout for scenario '{sc.name}'", key=("scenarios", i))
        r = rollouts[sc.name]
        solids = [Solid.of(b) for b in (*bodies, *sc.bodies)]
        place = None
        if space == "cartesian":
            pl = sc.plane or plane
            if pl is None:
                pl = DEFAULT_SHEET
                note = "no [plane] in dataset.toml: drawn on the default sheet (horizontal A4, centre [0.55, 0, 0.20])"
                if note not in warnings:
                    warnings.append(note)
            place = placement(pl, reference.x)
            solids.append(place.sheet())
        world = sim.World(robot, time_step=params.time_step, bodies=solids, park=park, joints=joints,
                          gains=params.gains, gravity=not params.gravity_compensation)
        try:
            # Baxter's torso is checked as convex parts (sim.convex_parts): only the pairs that touch at the
            # untucked pose (the shoulder mounts) are off, with the pairs within one arm (its cylinders
            # overlap at every joint; its limits keep the links apart).
            ignored = world.ignore_overlaps(_reference_pose(robot), same_arm=arm if robot == "baxter" else ())
            arm_ids = {world.link_index[n] for n in arm if n in world.link_index}
            ik_err = None
            t_cmd = r.time
            search = None
            t0 = time.perf_counter()
            if place is not None:
                xy = r.x[:, :2]
                targets = place.world(xy)
                if r.x.shape[1] > 2:
                    targets = targets + place.scale * r.x[:, 2:3] * place.n
                orn = quaternion(place.rotation())
                Q, ik_err = world.solve_ik(tip_link, tool, targets, orn, IIWA_REST)
                totals["ik_s"] += time.perf_counter() - t0
            else:
                if r.widen and r.amplitude is None:
                    search = _widen_search(world, r, idx, arm_ids, params, dmp.channels)
                    r = r.widened(search["amplitude"])
                    totals["search_s"] += time.perf_counter() - t0
                Q = r.x[:, idx]
                targets = np.zeros((len(Q), 3))
                for k, q in enumerate(Q):
                    world.set_q(q)
                    targets[k] = world.tip(tip_link, tool)
            tip_target = _interpolator(t_cmd, targets)
            frame_links = [n for n in robots.visual_links(robot) if n in world.link_index]
            check_every = max(1, int(round(1.0 / (100.0 * params.time_step))))
            frame_every = max(1, int(round(1.0 / (params.record_rate_hz * params.time_step))))
            m = world.play(t_cmd, Q, tip_link, tool, tip_target, arm_ids, frame_links,
                           check_every=check_every, frame_every=frame_every)
            totals["simulation_s"] += m.seconds
            obstacle_names = [n for n, (_, ob) in world.bodies.items() if ob]
        finally:
            world.close()
        t = m.time
        keep = t >= params.warm_up
        if not keep.any():
            keep[:] = True
        err_vec = m.tip - m.tip_target
        Qv, Qa = ck.joint_rates(t_cmd - t_cmd[0], Q)
        self_hits = [c for c in m.contacts if c[1] == "self" and c[4] <= TOUCH]
        body_hits = [c for c in m.contacts if c[1] != "self" and c[4] <= TOUCH]
        tc = t_cmd - t_cmd[0]
        results = []
        if ik_err is not None:
            results.append(ck.reach(tc, ik_err, params.ik_tolerance))
        results += [
            ck.position_limits(tc, Q, joints, {j: (lim.lower, lim.upper) for j, lim in limits.items()}),
            ck.speed_limits(tc, Qv, joints, rated, params.speed_factor),
            ck.contacts(self_hits, "self"),
            ck.contacts(body_hits, "contact"),
            ck.clearance(m.check_time, m.clearance, obstacle_names, m.closest_link, params.clearance),
            ck.tracking(t, np.linalg.norm(err_vec, axis=1), params.warm_up, params.tracking_tolerance),
        ]
        if place is not None and r.x.shape[1] == 2:
            results.append(ck.pen_contact(t, place.in_plane(m.tip)[:, 2], params.contact_tolerance))
        v = ck.verdict(results)
        fig = _figures(t, err_vec, place, keep, m, Qv, Qa, joints, rated, ik_err)
        least = m.clearance.min(axis=0) if len(m.clearance) else np.zeros(0)
        fig["least_clearance_m"] = {n: float(d) if np.isfinite(d) else None for n, d in zip(obstacle_names, least)}
        fig["contacts"] = len(body_hits)
        fig["self_collisions"] = len(self_hits)
        if search is not None:
            fig["widening"] = search
        if place is not None:
            fig["drawing_scale"] = place.scale
        arrays.append({"time": t, "q_target": m.q_target, "q": m.q, "tip": m.tip, "tip_target": m.tip_target,
                       "check_time": m.check_time, "clearance": m.clearance,
                       "frames_time": m.frames_time, "t_cmd": tc, "q_cmd": Q, "qd_cmd": Qv,
                       **{f"frame:{n}": f for n, f in m.frames.items()}})
        info.append({"name": sc.name, "expect": sc.expect, "description": sc.description, "verdict": v,
                     "summary": _summary(fig, solids, obstacle_names, r.widen, m),
                     "checks": results, "figures": fig, "joints": list(joints), "obstacles": obstacle_names,
                     "limits": {j: [limits[j].lower, limits[j].upper] for j in joints},
                     "rated_speed": {j: rated[j] for j in joints if j in rated},
                     "required_clearance_m": params.clearance,
                     "bodies": [{"name": s.name, "kind": s.kind, "center": s.center.tolist(), "size": s.size.tolist(),
                                 "orientation": s.orientation.tolist(), "obstacle": s.obstacle} for s in solids],
                     "placement": None if place is None else {
                         "origin": place.origin.tolist(), "ex": place.ex.tolist(), "ey": place.ey.tolist(),
                         "n": place.n.tolist(), "size": list(place.size), "scale": place.scale},
                     "tip_link": tip_link, "tool": tool,  # no wall times in an artifact: its hash must not vary
                     "self_collision_pairs_off": [list(p) for p in ignored]})
        if search is not None and not search["cleared"]:
            warnings.append(f"scenario {sc.name}: no amplitude up to {params.max_amplitude:g} clears every obstacle "
                            f"by {params.clearance * 100:.0f} cm (best {search['clearance_m'] * 100:.1f} cm)")
    out = PlaybackResult(robot=robot, arrays=tuple(arrays), info=tuple(info))
    met = [d["verdict"]["outcome"] == d["expect"] for d in info]
    metrics = {
        "summary": {"scenarios": len(info), "met": int(sum(met)), "robot": robot,
                    **{k: round(v, 4) for k, v in totals.items()}},
        "scenarios": {d["name"]: {"expect": d["expect"], "outcome": d["verdict"]["outcome"],
                                  "reason": d["verdict"]["reason"], **d["figures"]} for d in info},
        "warnings": warnings,
    }
    return {"playback": out}, metrics


def _summary(fig: dict, solids, obstacle_names, widen, m) -> dict:
    """The scenario's row in report.json's table: each obstacle's height and top, the arm's least clearance to
    it, which link comes nearest and whether over the obstacle's top or beside it, the widening (joints,
    factor, rad), the largest joint speed against its rating, the tip error."""
    row = {"obstacles": {}, "widen": list(widen) or None, "tip_rmse_m": fig["tip_rmse_m"],
           "max_speed_over_rated": max(fig["speed_over_rated"].values(), default=None)}
    by_name = {s.name: s for s in solids}
    for b, name in enumerate(obstacle_names):
        lo, hi = by_name[name].z_range()
        ob = {"height_m": hi - lo, "top_m": hi, "least_clearance_m": fig["least_clearance_m"].get(name),
              "nearest_link": None, "passes": None}
        if len(m.clearance) and np.isfinite(m.clearance[:, b]).any():
            i = int(np.nanargmin(np.where(np.isfinite(m.clearance[:, b]), m.clearance[:, b], np.nan)))
            ob["nearest_link"] = m.closest_link[i][b]
            # Nearest on the top face: the arm went over the obstacle; on a side face: round or beside it.
            ob["passes"] = "over" if m.closest_point[i, b, 2] >= hi - 1e-3 else "beside"
        row["obstacles"][name] = ob
    if "widening" in fig:
        row["amplitude"] = fig["widening"]["amplitude"]
        row["widening_rad"] = fig["widening"]["widening_rad"]
    return row


def _interpolator(t, X):
    def at(ts):
        return np.stack([np.interp(ts, t, X[:, c]) for c in range(X.shape[1])], axis=1)
    return at


def _widen_search(world, r, idx, arm_ids, params: PlaybackParams, channels) -> dict:
    """The smallest amplitude factor c in [1, max_amplitude] whose movement keeps every arm link at least
    ``clearance`` + 2 mm from each obstacle body (bisection on c; the DMP is linear in it, ``Rollout.widened``),
    and the widening it means: the largest change of each widened joint (rad)."""
    target = params.clearance + WIDEN_MARGIN
    every = max(1, len(r.x) // 300)

    def least(c):
        return world.kinematic_clearance(r.widened(c).x[:, idx], arm_ids, every=every)

    lo, hi = 1.0, params.max_amplitude
    d_lo = least(lo)
    if d_lo >= target:
        c, d, cleared = lo, d_lo, True
    else:
        d_hi = least(hi)
        if d_hi < target:
            c, d, cleared = hi, d_hi, False
        else:
            for _ in range(20):
                mid = 0.5 * (lo + hi)
                if least(mid) >= target:
                    hi = mid
                else:
                    lo = mid
                if hi - lo < 1e-3:
                    break
            c, d, cleared = hi, least(hi), True
    w = r.widened(c)
    change = {ch: float(np.abs(w.x[:, channels.index(ch)] - r.x[:, channels.index(ch)]).max()) for ch in r.widen}
    return {"amplitude": float(c), "cleared": bool(cleared), "clearance_m": float(d), "target_m": target,
            "widening_rad": change}

