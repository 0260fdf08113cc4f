"""A discrete dynamic movement primitive (paper eqs 24-27) in the Hoffmann et al. 2009 / Pastor et al.
2009 form, which neither collapses nor mirrors when the goal is close to (or on the other side of) the
start:

    tau v' = K (g - x) - D v - K (g - x0) s + K f(s) + c(x, v)
    tau x' = v
    tau s' = -alpha s,      s(0) = 1,  s(tau) = s_end

per channel, with D = 2 sqrt(K) (critical damping) and f(s) learned from a demonstration as

    f_target(t) = (tau^2 x'' + D tau x') / K - (g - x) + (g - x0) s(t).

The forcing term is encoded either by normalised radial basis functions,
``f(s) = s * sum_i psi_i(s) w_i / sum_i psi_i(s)`` with ``psi_i(s) = exp(-h_i (s - c_i)^2)``, the
weights fitted by (ridge) least squares, or by the paper's GMM/GMR over (s, f) (``kernels.gmr``).
Because f depends on the phase only, it is tabulated at the output samples (linearly interpolated at
the substeps; the phase itself is exact) and the rollout is a
compiled fixed-step loop (semi-implicit Euler at ``substeps`` per output sample) vectorised over channels.

Obstacles (Cartesian channels x, y[, z]): ``c(x, v)`` is the steering term of Hoffmann et al. 2009,
``gamma R v phi exp(-beta phi)`` (R turns v by 90 degrees away from the obstacle, phi the angle between
v and the direction to the obstacle), plus a barrier ``eta (1/d - 1/d0) / d^2`` along the outward
normal within ``d0`` of the obstacle surface, which keeps the trajectory out of the obstacle inflated
by the clearance (steering alone bends the path but guarantees no distance).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def phase(t, tau, alpha):
    return np.exp(-alpha * np.asarray(t) / tau)


def rbf_basis(n: int, alpha: float):
    """Centres spaced evenly in time (so exponentially in s) and widths from the spacing."""
    c = np.exp(-alpha * np.linspace(0.0, 1.0, n))
    d = np.diff(c)
    h = np.empty(n)
    h[:-1] = 1.0 / (0.55 * d) ** 2
    h[-1] = h[-2]
    return c, h


def rbf_features(s, c, h):
    """Features ``s psi_i(s) / sum_j psi_j(s)`` of shape (n, n_basis) (compiled; a basis further than
    ``RBF_CUTOFF`` widths from s contributes exp(-RBF_CUTOFF^2 / 2) < 1e-13 of its peak and is skipped)."""
    s = np.ascontiguousarray(s, dtype=np.float64)
    out = np.zeros((len(s), len(c)))
    _rbf_features(s, np.ascontiguousarray(c), np.ascontiguousarray(h), out)
    return out


RBF_CUTOFF = 7.7  # widths (1 / sqrt(2 h)) beyond which a basis is treated as 0


@njit(cache=True, nogil=True)
def _rbf_features(s, c, h, out):
    n, B = out.shape
    reach = np.empty(B)
    for i in range(B):
        reach[i] = RBF_CUTOFF / math.sqrt(2.0 * h[i])
    for k in range(n):
        tot = 0.0
        for i in range(B):
            d = s[k] - c[i]
            if d > reach[i] or d < -reach[i]:
                continue
            v = math.exp(-h[i] * d * d)
            out[k, i] = v
            tot += v
        if tot > 0.0:
            scale = s[k] / tot
            for i in range(B):
                out[k, i] *= scale
        else:  # beyond every basis (past the last centre): the normalised form's limit, the nearest basis
            best, bi = np.inf, 0
            for i in range(B):
                e = h[i] * (s[k] - c[i]) ** 2
                if e < best:
                    best, bi = e, i
            out[k, bi] = s[k]


def forcing_target(t, x, tau, alpha, K, D):
    """f_target of shape (n, C) for demo samples x (n, C) at times t (n,)."""
    xd = np.gradient(x, t, axis=0)
    xdd = np.gradient(xd, t, axis=0)
    x0, g = x[0], x[-1]
    s = phase(t - t[0], tau, alpha)[:, None]
    return (tau ** 2 * xdd + D * tau * xd) / K - (g - x) + (g - x0) * s


def fit_rbf(t, x, n_weights, alpha, K, D, ridge=1e-8):
    """Weights (n_weights, C) of the RBF forcing term for one demo."""
    tau = float(t[-1] - t[0])
    F = forcing_target(t, x, tau, alpha, K, D)
    c, h = rbf_basis(n_weights, alpha)
    Phi = rbf_features(phase(t - t[0], tau, alpha), c, h)
    A = Phi.T @ Phi + ridge * np.eye(n_weights)
    return np.linalg.solve(A, Phi.T @ F)


# obstacles: kind 0 = sphere (centre, radius), 1 = box (centre, half sizes); padded to 3-D
@njit(cache=True, nogil=True)
def _closest(kind, centre, size, p, q):
    """Closest point q of the obstacle surface region to p; returns the distance to the obstacle
    (0 inside a box; a sphere's radius subtracted)."""
    if kind == 0:
        dd = 0.0
        for i in range(3):
            q[i] = centre[i]
            dd += (p[i] - centre[i]) ** 2
        return math.sqrt(dd) - size[0]
    dd = 0.0
    for i in range(3):
        lo = centre[i] - size[i]
        hi = centre[i] + size[i]
        v = p[i]
        if v < lo:
            v = lo
        elif v > hi:
            v = hi
        q[i] = v
        dd += (p[i] - v) ** 2
    return math.sqrt(dd)


@njit(cache=True, nogil=True)
def rollout(x0, g, tau, alpha, F, K, D, dt, substeps, obs_kind, obs_centre, obs_size, clearance, gamma, beta,
            eta, d0, X, V, A):
    """Integrate from x0 (C,) towards g (C,); ``F`` (n_out, C) tabulates the forcing term at the output
    samples (linearly interpolated between them at the substeps; the phase itself is exact). Writes
    positions, velocities (dx/dt) and accelerations at the n_out output samples, the first at t = 0.

    Obstacles need C in (2, 3): the first channels are x, y[, z]. Returns the least distance to an
    obstacle's surface met (inf without obstacles)."""
    n_out, C = X.shape
    x = x0.copy()
    v = np.zeros(C)
    h = dt / substeps
    p = np.zeros(3)
    q = np.zeros(3)
    vv = np.zeros(3)
    cpl = np.zeros(C)
    nobs = obs_kind.shape[0]
    least = np.inf
    for c in range(C):
        X[0, c] = x0[c]
        V[0, c] = 0.0
        A[0, c] = (K * F[0, c]) / (tau * tau)
    for k in range(1, n_out):
        for sub in range(substeps):
            step = (k - 1) * substeps + sub
            frac = sub / substeps
            sph = math.exp(-alpha * step * h / tau)
            cpl[:] = 0.0
            if nobs > 0:
                for i in range(3):
                    p[i] = x[i] if i < C else 0.0
                    vv[i] = v[i] / tau if i < C else 0.0
                for o in range(nobs):
                    raw = _closest(obs_kind[o], obs_centre[o], obs_size[o], p, q)
                    if raw < least:
                        least = raw
                    dist = raw - clearance[o]
                    # steering (Hoffmann 2009): turn v away from the obstacle direction
                    ox, oy, oz = q[0] - p[0], q[1] - p[1], q[2] - p[2]
                    on = math.sqrt(ox * ox + oy * oy + oz * oz)
                    vn = math.sqrt(vv[0] ** 2 + vv[1] ** 2 + vv[2] ** 2)
                    if on > 1e-12 and vn > 1e-12:
                        cosphi = (ox * vv[0] + oy * vv[1] + oz * vv[2]) / (on * vn)
                        cosphi = min(1.0, max(-1.0, cosphi))
                        phi = math.acos(cosphi)
                        # r = o x v; R v = r x v / |r| (v turned by 90 degrees about r, away from o)
                        rx = oy * vv[2] - oz * vv[1]
                        ry = oz * vv[0] - ox * vv[2]
                        rz = ox * vv[1] - oy * vv[0]
                        rn = math.sqrt(rx * rx + ry * ry + rz * rz)
                        if rn < 1e-12 * on * vn:  # heading straight at it: pick a side (in the x-y plane)
                            rx, ry, rz = 0.0, 0.0, 1.0
                            rn = 1.0
                        rx, ry, rz = rx / rn, ry / rn, rz / rn
                        tx = ry * vv[2] - rz * vv[1]
                        ty = rz * vv[0] - rx * vv[2]
                        tz = rx * vv[1] - ry * vv[0]
                        amp = gamma * phi * math.exp(-beta * phi)
                        if C > 0:
                            cpl[0] += amp * tx * tau
                        if C > 1:
                            cpl[1] += amp * ty * tau
                        if C > 2:
                            cpl[2] += amp * tz * tau
                    # barrier along the outward normal
                    if dist < d0:
                        dd = max(dist, 1e-4 * d0)
                        if on > 1e-12:
                            nx, ny, nz = -ox / on, -oy / on, -oz / on
                        else:  # inside a box: push along the largest exit direction (x)
                            nx, ny, nz = 1.0, 0.0, 0.0
                        mag = eta * (1.0 / dd - 1.0 / d0) / (dd * dd)
                        if C > 0:
                            cpl[0] += mag * nx
                        if C > 1:
                            cpl[1] += mag * ny
                        if C > 2:
                            cpl[2] += mag * nz
            for c in range(C):
                f = F[k - 1, c] + frac * (F[k, c] - F[k - 1, c])
                acc = (K * (g[c] - x[c]) - D * v[c] - K * (g[c] - x0[c]) * sph + K * f + cpl[c]) / tau
                v[c] += h * acc
                x[c] += h * v[c] / tau
                if sub == substeps - 1:
                    A[k, c] = acc / tau
        for c in range(C):
            X[k, c] = x[c]
            V[k, c] = v[c] / tau
    return least
