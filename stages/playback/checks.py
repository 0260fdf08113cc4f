"""The checks behind a playback verdict (numpy only: testable without a simulator).

Each check gives ``{"check", "passed", "value", "limit", "unit", "when", "where", "message"}``; the verdict is
``success`` when every check passes, else ``failure`` with the first check that failed in the order below
(the commanded movement first: a target out of reach or a limit the command breaks explains what the
simulation then shows)."""

from __future__ import annotations

import numpy as np

ORDER = ("reach", "position_limit", "speed_limit", "self_collision", "contact", "clearance", "tracking",
         "pen_contact")


def _check(name, passed, value, limit, unit, message, when=None, where=None):
    return {"check": name, "passed": bool(passed), "value": None if value is None else float(value),
            "limit": None if limit is None else float(limit), "unit": unit, "when": None if when is None
            else round(float(when), 4), "where": where, "message": message}


def reach(t, ik_error, tolerance):
    k = int(np.argmax(ik_error))
    e = float(ik_error[k])
    return _check("reach", e <= tolerance, e, tolerance, "m",
                  f"target out of reach at {t[k]:.2f} s: the pen tip stays {e * 1e3:.1f} mm from it "
                  f"(IK tolerance {tolerance * 1e3:.1f} mm)" if e > tolerance else
                  f"every target reached by IK within {e * 1e3:.3f} mm", t[k], None)


def position_limits(t, Q, joints, limits):
    """The commanded positions against each joint's [lower, upper] (rad)."""
    worst, out = 0.0, None
    for j, name in enumerate(joints):
        lo, hi = limits[name]
        over = np.maximum(Q[:, j] - hi, lo - Q[:, j])
        k = int(np.argmax(over))
        if over[k] > worst:
            worst, out = float(over[k]), (name, k, Q[k, j], lo, hi)
    if out is None:
        return _check("position_limit", True, 0.0, 0.0, "rad", "every joint within its position limits")
    name, k, v, lo, hi = out
    return _check("position_limit", False, worst, 0.0, "rad", f"joint {name} at {t[k]:.2f} s: {v:.3f} rad, "
                  f"limits [{lo:.3f}, {hi:.3f}]", t[k], name)


def joint_rates(t, Q):
    """Speeds and accelerations (n, J) of a trajectory by central differences (rad/s, rad/s^2)."""
    V = np.gradient(Q, t, axis=0)
    A = np.gradient(V, t, axis=0)
    return V, A


def speed_limits(t, V, joints, rated, factor):
    """The largest |speed| of each joint against ``factor`` x its rated speed (rad/s)."""
    worst, out = -np.inf, None
    for j, name in enumerate(joints):
        if name not in rated:
            continue
        limit = factor * rated[name]
        k = int(np.argmax(np.abs(V[:, j])))
        ratio = abs(V[k, j]) / limit
        if ratio > worst:
            worst, out = ratio, (name, k, abs(V[k, j]), limit)
    if out is None:
        return _check("speed_limit", True, None, None, "rad/s", "no rated speeds known: not checked")
    name, k, v, limit = out
    ok = v <= limit
    msg = (f"joint {name} at {t[k]:.2f} s: {v:.2f} rad/s, limit {limit:.2f}" if not ok else
           f"fastest joint {name}: {v:.2f} rad/s, {100 * v / limit:.0f} % of its limit {limit:.2f}")
    return _check("speed_limit", ok, v, limit, "rad/s", msg, t[k], name)


def contacts(events, kind):
    """``events``: (time, other, link, other link, distance) from the simulation; kind "self" or "contact"."""
    hits = [e for e in events if (e[1] == "self") == (kind == "self")]
    if not hits:
        return _check("self_collision" if kind == "self" else "contact", True, 0, 0, "contacts",
                      "no self-collision" if kind == "self" else "no contact with any body")
    t, other, link, olink, _ = hits[0]
    if kind == "self":
        return _check("self_collision", False, len(hits), 0, "contacts",
                      f"self-collision at {t:.2f} s: {link} touches {olink}", t, link)
    return _check("contact", False, len(hits), 0, "contacts", f"contact at {t:.2f} s: {link} touches {other}",
                  t, link)


def clearance(t, D, names, links, required):
    """D (m, B): least distance of the arm to each obstacle body at the check instants."""
    if D.size == 0:
        return _check("clearance", True, None, required, "m", "no obstacle in the scene")
    k, b = np.unravel_index(int(np.argmin(D)), D.shape)
    d = float(D[k, b])
    ok = d >= required
    msg = (f"clearance to {names[b]} at {t[k]:.2f} s: {d * 100:.1f} cm ({links[k][b]}), required "
           f"{required * 100:.1f} cm") if not ok else \
        f"least clearance {d * 100:.1f} cm to {names[b]} ({links[k][b]} at {t[k]:.2f} s)"
    return _check("clearance", ok, d, required, "m", msg, t[k], names[b])


def tracking(t, err, warm_up, tolerance):
    """``err`` (n,) distance of the pen tip (end effector) from its target; RMSE after ``warm_up`` s."""
    keep = t >= warm_up
    if not keep.any():
        keep = np.ones_like(t, dtype=bool)
    rmse = float(np.sqrt(np.mean(err[keep] ** 2)))
    k = int(np.argmax(np.where(keep, err, -1)))
    ok = rmse <= tolerance
    msg = (f"tracking error {rmse * 1e3:.2f} mm RMSE after {warm_up:g} s (max {err[k] * 1e3:.2f} mm at "
           f"{t[k]:.2f} s), tolerance {tolerance * 1e3:.2f} mm")
    return _check("tracking", ok, rmse, tolerance, "m", msg, t[k], None)


def pen_contact(t, height, tolerance):
    """``height`` (n,): the pen tip's signed distance from the sheet (m); it must stay within tolerance."""
    k = int(np.argmax(np.abs(height)))
    h = float(height[k])
    ok = abs(h) <= tolerance
    side = "above" if h > 0 else "into"
    msg = (f"pen {abs(h) * 1e3:.2f} mm {side} the sheet at {t[k]:.2f} s, tolerance {tolerance * 1e3:.1f} mm"
           if not ok else f"pen on the sheet throughout (within {abs(h) * 1e3:.2f} mm)")
    return _check("pen_contact", ok, abs(h), tolerance, "m", msg, t[k], None)


def verdict(checks: list[dict]) -> dict:
    """``success``, or ``failure`` with the first failed check (in ``ORDER``) as the reason."""
    ranked = sorted(checks, key=lambda c: ORDER.index(c["check"]))
    failed = [c for c in ranked if not c["passed"]]
    if not failed:
        return {"outcome": "success", "reason": "every check passed", "failed_check": None}
    return {"outcome": "failure", "reason": failed[0]["message"], "failed_check": failed[0]["check"],
            "when": failed[0]["when"]}
