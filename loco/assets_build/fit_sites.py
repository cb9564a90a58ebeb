"""Fixed-site approximations of OpenSim's moving and conditional path points.

MuJoCo's spatial tendons run through fixed sites. OpenSim's quadriceps insert through a
``MovingPathPoint`` in the tibia frame (a spline of knee angle: Delp 1990's patella), and the
hamstrings/gastrocnemius have ``ConditionalPathPoint`` via points that exist only over part
of the knee range. Freezing these points at their neutral location gives wrong moment arms
away from neutral (quadriceps too large by ~35 % even at neutral; gastrocnemius changes sign
in deep flexion). Instead, the site location is *fitted*: the (x, y) of the approximated
point in its body frame minimises, over a grid of knee angles, the squared difference
between the MuJoCo moment arm (central difference of the compiled model's tendon length)
and the OpenSim one (:mod:`loco.assets_build.moment_arms`), weighted x1 over the gait range
(-90..10 deg) and x0.3 elsewhere, plus terms for the relative error at neutral, a
sign-mismatch penalty and the MTU length at neutral. A small Nelder-Mead search (no SciPy
dependency) does the minimisation.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np


def nelder_mead(f: Callable[[np.ndarray], float], x0: np.ndarray, step: float = 0.01,
                iters: int = 300, tol: float = 1e-10) -> np.ndarray:
    """Minimise ``f`` from ``x0`` with the standard Nelder-Mead simplex method."""
    n = len(x0)
    simplex = [x0.astype(float)] + [x0 + step * np.eye(n)[i] for i in range(n)]
    vals = [f(x) for x in simplex]
    for _ in range(iters):
        order = np.argsort(vals)
        simplex = [simplex[i] for i in order]
        vals = [vals[i] for i in order]
        if abs(vals[-1] - vals[0]) < tol:
            break
        centroid = np.mean(simplex[:-1], axis=0)
        xr = centroid + (centroid - simplex[-1])
        fr = f(xr)
        if fr < vals[0]:
            xe = centroid + 2 * (centroid - simplex[-1])
            fe = f(xe)
            simplex[-1], vals[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < vals[-2]:
            simplex[-1], vals[-1] = xr, fr
        else:
            xc = centroid + 0.5 * (simplex[-1] - centroid)
            fc = f(xc)
            if fc < vals[-1]:
                simplex[-1], vals[-1] = xc, fc
            else:
                simplex = [simplex[0] + 0.5 * (s - simplex[0]) for s in simplex]
                vals = [f(s) for s in simplex]
    return simplex[int(np.argmin(vals))]


class TendonProbe:
    """Tendon length and moment arm of a compiled model at a joint configuration."""

    def __init__(self, model: mujoco.MjModel):
        self.m = model
        self.d = mujoco.MjData(model)

    def length(self, tendon: int, q: dict[str, float]) -> float:
        d, m = self.d, self.m
        d.qpos[:] = m.qpos0
        for name, v in q.items():
            d.qpos[m.joint(name).qposadr[0]] = v
        mujoco.mj_kinematics(m, d)
        mujoco.mj_tendon(m, d)
        return float(d.ten_length[tendon])

    def moment_arm(self, tendon: int, joint: str, q: dict[str, float], h: float = 1e-5) -> float:
        """``-dl/dq``, the same sign convention as OpenSim."""
        qp, qm = dict(q), dict(q)
        qp[joint] = q.get(joint, 0.0) + h
        qm[joint] = q.get(joint, 0.0) - h
        return -(self.length(tendon, qp) - self.length(tendon, qm)) / (2 * h)


def fit_path(model: mujoco.MjModel, tendon: str, sites: list[str], joint: str,
             q_grid: np.ndarray, ref_arm: np.ndarray, ref_len0: float) -> dict[str, np.ndarray]:
    """Fit the (x, y) of ``sites`` (in their body frames) so the tendon's moment arm about
    ``joint`` follows ``ref_arm`` over ``q_grid`` (which must contain 0, the neutral pose).

    Modifies ``model.site_pos`` in place and returns the fitted site positions.
    """
    probe = TendonProbe(model)
    t = model.tendon(tendon).id
    sids = [model.site(s).id for s in sites]
    x0 = np.concatenate([model.site_pos[s][:2] for s in sids])
    deg = np.degrees(q_grid)
    w = np.where((deg >= -90) & (deg <= 10), 1.0, 0.3)
    i0 = int(np.argmin(np.abs(q_grid)))
    scale = np.max(np.abs(ref_arm))

    def apply(x: np.ndarray) -> None:
        for k, s in enumerate(sids):
            model.site_pos[s][:2] = x[2 * k : 2 * k + 2]

    def cost(x: np.ndarray) -> float:
        apply(x)
        arm = np.array([probe.moment_arm(t, joint, {joint: q}) for q in q_grid])
        err = np.sum(w * (arm - ref_arm) ** 2) / np.sum(w) / scale**2
        neutral = ((arm[i0] - ref_arm[i0]) / ref_arm[i0]) ** 2
        sign = np.mean(np.maximum(0.0, 0.001 - arm * np.sign(ref_arm)) ** 2) / scale**2
        l0 = (probe.length(t, {}) - ref_len0) / 0.01
        return float(err + 2.0 * neutral + 1000.0 * sign + 0.05 * l0**2)

    best = nelder_mead(cost, x0, step=0.01, iters=400)
    apply(best)
    return {s: model.site_pos[model.site(s).id].copy() for s in sites}
