"""Stage ``dmp`` (paper eqs 24-27): a discrete DMP learned from the GMR trajectory (RBF encoding) or
from the forcing terms of all aligned demos (the paper's GMM/GMR encoding), its reproduction, and one
generalised trajectory per scenario of the dataset (new start / goal / offset, spatial scale, time
scale, obstacles). The maths is in ``kernels.dmp``."""

from __future__ import annotations

import dataclasses

import numpy as np

from contract.errors import ConfigError
from kernels import dmp as kn
from kernels.dtw import dtw_distance
from stages.schema import DmpParams, Scenario
from stages.types import Alignment, DmpResult, Rollout, Trajectory


class Primitive:
    """A learned DMP: ``forcing(s)`` and the demonstration's start, goal and duration."""

    def __init__(self, params: DmpParams, tau: float, x0: np.ndarray, g: np.ndarray):
        self.p, self.tau, self.x0, self.g = params, tau, x0, g
        self.gmm = None  # (priors, means, covariances) of the GMR encoding; None for RBF weights
        self.K = params.stiffness
        self.D = 2.0 * np.sqrt(self.K)

    @classmethod
    def from_trajectory(cls, t, x, params: DmpParams):
        """RBF encoding, weights fitted by least squares to one trajectory (n,) x (n, C)."""
        self = cls(params, float(t[-1] - t[0]), x[0].copy(), x[-1].copy())
        self.weights = kn.fit_rbf(t, x, params.n_weights, params.alpha, self.K, self.D, params.ridge)
        self.centres, self.widths = kn.rbf_basis(params.n_weights, params.alpha)
        return self

    @classmethod
    def from_demos(cls, t, demos, params: DmpParams, ref=None):
        """The paper's encoding: a GMM over (s, f_1..f_C) of every aligned demo's forcing term, f(s) by
        GMR. Start, goal and duration from ``ref`` (n, C) (the GMR trajectory) or the demos' mean."""
        from kernels.mixture import fit_time_em

        ref = demos.mean(axis=0) if ref is None else ref
        self = cls(params, float(t[-1] - t[0]), ref[0].copy(), ref[-1].copy())
        s = kn.phase(t - t[0], self.tau, params.alpha)
        rows = [np.c_[s, kn.forcing_target(t, d, self.tau, params.alpha, self.K, self.D)] for d in demos]
        # Time-based initialisation (K slices of s) and the compiled EM (scikit-learn's updates and stopping
        # rule: tol 1e-4 on the mean log-likelihood, at most 200 iterations).
        w, mu, S, _ = fit_time_em(np.concatenate(rows), params.gmr_components, reg=1e-8, max_iter=200, tol=1e-4)
        self.gmm = (w, mu, S)
        return self

    def forcing(self, s):
        """f(s). Past the demonstration (s < s_end = exp(-alpha)), where no sample constrains it, the
        forcing term hands over to the plain spring-damper on the system's own time scale:

            f(s) = (g - x0) s + [f(s_end) - (g - x0) s_end] (s / s_end)^(sqrt(K) / alpha)

        The first part cancels the phase term ``-K (g - x0) s`` of the transformation system, so the
        system's equilibrium is g; the bracket, what the demo's last velocity and acceleration left in
        f(s_end), decays as exp(-sqrt(K) (t - tau) / tau), the undamped natural frequency of the system
        (continuous at s_end, no jump in acceleration). The rollout then comes to rest on g within a few
        tenths of tau (``DmpParams.settle``). (x0, g: the demonstration's, as in f_target.)"""
        s = np.asarray(s, dtype=float)
        s_end = float(np.exp(-self.p.alpha))
        past = s < s_end
        f = self._forcing(np.where(past, s_end, s))
        if past.any():
            phase_part = (self.g - self.x0)[None, :]
            rest = f[past] - phase_part * s_end
            fade = (s[past] / s_end) ** (np.sqrt(self.K) / self.p.alpha)
            f[past] = phase_part * s[past][:, None] + rest * fade[:, None]
        return f

    def _forcing(self, s):
        if self.gmm is None:
            return kn.rbf_features(s, self.centres, self.widths) @ self.weights
        from kernels.gmr import gmr

        w, mu, cov = self.gmm
        f, _, _ = gmr(w, mu, cov, np.asarray(s)[:, None], [0], list(range(1, mu.shape[1])))
        return f

    def generate(self, *, x0=None, g=None, tau=None, scale=1.0, obstacles=(), clearance=0.0, amplitude=None):
        """Roll out at the control rate; returns a ``Rollout``. ``amplitude`` (C,) multiplies each channel's
        forcing term (start and goal stay: the movement's excursion between them grows or shrinks)."""
        p = self.p
        x0 = self.x0 if x0 is None else np.asarray(x0, float)
        g = self.g if g is None else np.asarray(g, float)
        tau = self.tau if tau is None else float(tau)
        dt = 1.0 / p.control_rate_hz
        n_out = int(round(tau * (1.0 + p.settle) / dt)) + 1
        s = np.exp(-p.alpha * (np.arange(n_out) * dt) / tau)
        F = self.forcing(s) * scale
        if amplitude is not None:
            F = F * np.asarray(amplitude, dtype=float)[None, :]
        F = np.ascontiguousarray(F)
        C = len(x0)
        kinds = np.array([0 if o[0] in ("point", "sphere") else 1 for o in obstacles], dtype=np.int64)
        centres = np.zeros((len(obstacles), 3))
        sizes = np.zeros((len(obstacles), 3))
        for i, (kind, centre, size) in enumerate(obstacles):
            centres[i, :len(centre)] = centre
            sizes[i, :len(size)] = size
        X, V, A = np.zeros((n_out, C)), np.zeros((n_out, C)), np.zeros((n_out, C))
        least = kn.rollout(x0, g, tau, p.alpha, F, self.K, self.D, dt, p.substeps, kinds, centres, sizes,
                           np.full(len(obstacles), clearance), p.steering_gain, p.steering_beta,
                           p.barrier_gain, p.barrier_range, X, V, A)
        return Rollout(name="", time=np.arange(n_out) * dt, x=X, v=V, a=A, least_distance=float(least),
                       x0=x0, goal=g)


def _vector(sc: Scenario, key: str, value, C: int, channels, where: tuple) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (C,):
        raise ConfigError(f"dataset key 'scenarios.{sc.name}.{key}': expected {C} values (one per channel "
                          f"{list(channels)}), found {len(v)}", key=where + (key,))
    return v


#: A rollout is at most this many samples (0.3 GB per rollout of 7 channels with velocity and acceleration).
MAX_ROLLOUT_SAMPLES = 2_000_000


def scenario_rollout(prim: Primitive, sc: Scenario, channels, space: str, params: DmpParams, index: int = 0):
    """The rollout of scenario ``sc`` (``scenarios[index]`` of the dataset, named in messages)."""
    where = ("scenarios", index)
    C = len(channels)
    g = prim.g if sc.goal is None else _vector(sc, "goal", sc.goal, C, channels, where)
    if sc.offset is not None:
        g = g + _vector(sc, "offset", sc.offset, C, channels, where)
    x0 = prim.x0 if sc.start is None else _vector(sc, "start", sc.start, C, channels, where)
    scale = 1.0 if sc.scale is None else float(sc.scale)
    if sc.scale is not None:  # the whole movement scaled about its goal (the system is linear in x - g)
        x0 = g + scale * (x0 - g)
    tau = prim.tau / (sc.time_scale or 1.0)
    n_out = tau * (1.0 + params.settle) * params.control_rate_hz
    if n_out > MAX_ROLLOUT_SAMPLES:
        raise ConfigError(f"key 'scenarios[{index}].time_scale' (scenario {sc.name}): {sc.time_scale:g} makes it last "
                          f"{tau * (1.0 + params.settle):.4g} s, {n_out:.3g} samples at {params.control_rate_hz:g} Hz "
                          f"(at most {MAX_ROLLOUT_SAMPLES:.0e}): slow it down less", key=(*where, "time_scale"))
    obstacles = []
    if sc.obstacle is not None:
        if space != "cartesian" or channels[:2] != ("x", "y"):
            raise ConfigError(f"dataset key 'scenarios.{sc.name}.obstacle': obstacles need a Cartesian "
                              f"dataset whose channels start with x, y; found {list(channels)}",
                              key=where + ("obstacle",))
        o = sc.obstacle  # the schema checked its shape: a box has a size, a sphere a radius
        size = (o.radius or 0.0,) if o.kind in ("point", "sphere") else tuple(0.5 * np.asarray(o.size))
        obstacles.append((o.kind, tuple(o.center), size))
    if not sc.widen:
        return prim.generate(x0=x0, g=g, tau=tau, scale=scale, obstacles=obstacles, clearance=params.clearance)
    missing = [c for c in sc.widen if c not in channels]
    if missing:
        raise ConfigError(f"dataset key 'scenarios.{sc.name}.widen': {missing} not among the channels "
                          f"{list(channels)}", key=where + ("widen",))
    if obstacles:
        raise ConfigError(f"dataset key 'scenarios.{sc.name}': widen with an obstacle is not supported (the "
                          f"steering term is not linear in the amplitude)", key=where + ("widen",))
    amp = np.ones(C)
    idx = [list(channels).index(c) for c in sc.widen]
    amp[idx] = sc.amplitude or 1.0
    r = prim.generate(x0=x0, g=g, tau=tau, scale=scale, amplitude=amp)
    amp[idx] += 1.0
    r2 = prim.generate(x0=x0, g=g, tau=tau, scale=scale, amplitude=amp)
    return dataclasses.replace(r, widen=tuple(sc.widen), amplitude=sc.amplitude,
                               direction=(r2.x - r.x, r2.v - r.v, r2.a - r.a))


def run(synthesis: Trajectory, alignment: Alignment, *, params: DmpParams, scenarios: tuple, space: str,
        robot: str | None = None, ctx=None):
    """``robot``: in joint space, every rollout is held against its URDF position limits (a warning names the
    rollouts and joints that leave them; playback judges speeds); the recording draws the limits."""
    t, ref = synthesis.time, synthesis.mean
    if params.encoding == "rbf":
        prim = Primitive.from_trajectory(t, ref, params)
    else:
        prim = Primitive.from_demos(t, alignment.aligned, params, ref=ref)
    rep = prim.generate()
    rep = rep.renamed("reproduction")
    target = alignment.aligned.mean(axis=0)
    rep_at_ref = np.stack([np.interp(t - t[0], rep.time, rep.x[:, c]) for c in range(ref.shape[1])], axis=1)
    err = np.sqrt(np.sum((rep_at_ref - target) ** 2, axis=1))
    rollouts = [rep]
    per = {}
    for i, sc in enumerate(scenarios):
        r = scenario_rollout(prim, sc, synthesis.channels, space, params, i).renamed(sc.name)
        rollouts.append(r)
        per[sc.name] = {"duration_s": float(r.time[-1]), "final_goal_error": float(np.linalg.norm(r.x[-1] - r.goal)),
                        "max_speed": float(np.linalg.norm(r.v, axis=1).max()),
                        "max_acceleration": float(np.linalg.norm(r.a, axis=1).max()),
                        "least_obstacle_distance": None if not np.isfinite(r.least_distance) else r.least_distance}
    out = DmpResult(channels=synthesis.channels, units=synthesis.units, encoding=params.encoding,
                    rollouts=tuple(rollouts))
    metrics = {
        "summary": {"encoding": params.encoding, "rmse_to_demo_mean": float(np.sqrt(np.mean(err ** 2))),
                    "max_error_to_demo_mean": float(err.max()),
                    "final_goal_error": float(np.linalg.norm(rep.x[-1] - prim.g)),
                    "goal_error_at_demo_end": float(np.linalg.norm(rep_at_ref[-1] - prim.g)),
                    "settle_s": float(rep.time[-1] - prim.tau), "scenarios": len(scenarios)},
        "dtw_to_each_demo": {n: float(dtw_distance(rep.x, a)) for n, a in zip(alignment.names, alignment.aligned)},
        "scenarios": per,
    }
    beyond = _beyond_limits(rollouts, synthesis.channels, robot) if space == "joint" and robot else {}
    metrics["beyond_limits"] = beyond
    metrics["warnings"] = [f"rollout {name}: {b['joint']} leaves its position limits [{b['lower']:.2f}, "
                           f"{b['upper']:.2f}] rad by {b['excess_rad']:.3f} rad at {b['t_s']:.2f} s"
                           + (f" ({b['joints']} joints beyond)" if b["joints"] > 1 else "")
                           for name, b in beyond.items()]
    return {"dmp": out}, metrics


def _beyond_limits(rollouts, channels, robot) -> dict:
    """Rollout -> its worst excursion beyond a joint's URDF position limits (channels that are joints)."""
    from stages import robots

    try:
        lim = robots.joint_limits(robot)
    except (KeyError, ValueError, FileNotFoundError):
        return {}
    idx = [(c, lim[name]) for c, name in enumerate(channels) if name in lim]
    out = {}
    for r in rollouts:
        worst, n = None, 0
        for c, jl in idx:
            x = r.x[:, c]
            over = np.maximum(x - jl.upper, jl.lower - x)
            k = int(np.argmax(over))
            if over[k] > 1e-9:
                n += 1
                if worst is None or over[k] > worst["excess_rad"]:
                    worst = {"joint": channels[c], "excess_rad": float(over[k]), "t_s": float(r.time[k]),
                             "lower": jl.lower, "upper": jl.upper}
        if worst is not None:
            out[r.name] = {**worst, "joints": n}
    return out
