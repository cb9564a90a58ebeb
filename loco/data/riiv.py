"""State preprocessing of paper 003 section 3.4: DIRECT (Eq. 3) and RIIV (Eq. 4-5).

State s = [t_A, d_A, t_C, d_C, theta_f] (Eq. 1). Raw sensor timings zeta are in seconds,
theta_f in degrees.

- DIRECT (Eq. 3): s = 2 (zeta - min zeta) / (max zeta - min zeta) - 1, with min/max over a
  data set (component-wise); `direct_stats` computes them, `direct` applies them.
- RIIV (Eq. 4): xi = zeta / T (timings as a fraction of the gait cycle of length T; the
  knee angle is not a timing and is left as it is), then (Eq. 5)
  s = 2 (xi - inf) / (sup - inf) - 1 with the literature inf/sup of Table 6.
"""

from __future__ import annotations

import numpy as np

# Table 6: inf/sup of [t_A, d_A, t_C, d_C] (fraction of the cycle) and theta_f (deg).
RIIV_INF = np.array([0.10, 0.10, 0.60, 0.10, 53.0])
RIIV_SUP = np.array([0.20, 0.30, 0.75, 0.30, 78.0])
TIMING = np.array([True, True, True, True, False])  # which components Eq. 4 divides by T


def direct_stats(zeta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Component-wise (min, max) of raw states `zeta` [N, 5] (Eq. 3)."""
    z = np.asarray(zeta, dtype=float)
    return z.min(0), z.max(0)


def direct(zeta: np.ndarray, lo: np.ndarray | None = None, hi: np.ndarray | None = None
           ) -> np.ndarray:
    """Eq. 3; `lo`/`hi` default to the min/max of `zeta` itself. A constant component
    (max == min) maps to 0."""
    z = np.asarray(zeta, dtype=float)
    if lo is None or hi is None:
        lo, hi = direct_stats(z)
    span = np.asarray(hi, float) - np.asarray(lo, float)
    safe = np.where(span > 0, span, 1.0)
    return np.where(span > 0, 2.0 * (z - lo) / safe - 1.0, 0.0)


def to_cycle_fraction(zeta: np.ndarray, stride_time: np.ndarray | float) -> np.ndarray:
    """Eq. 4: timings (s) divided by the cycle length T (s); theta_f unchanged."""
    z = np.asarray(zeta, dtype=float)
    T = np.asarray(stride_time, dtype=float)
    if T.ndim and T.shape[-1] != 1:
        T = T[..., None]
    return np.where(TIMING, z / T, z)


def riiv_scale(xi: np.ndarray) -> np.ndarray:
    """Eq. 5 with the Table 6 inf/sup (timings as fractions, theta_f in degrees)."""
    return 2.0 * (np.asarray(xi, float) - RIIV_INF) / (RIIV_SUP - RIIV_INF) - 1.0


def riiv_unscale(s: np.ndarray) -> np.ndarray:
    """Inverse of Eq. 5: fractions of the cycle (timings) and degrees (theta_f)."""
    return (np.asarray(s, float) + 1.0) / 2.0 * (RIIV_SUP - RIIV_INF) + RIIV_INF


def riiv(zeta: np.ndarray, stride_time: np.ndarray | float) -> np.ndarray:
    """Eq. 4 then Eq. 5."""
    return riiv_scale(to_cycle_fraction(zeta, stride_time))


def action_divergence(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Eq. 6 per component, averaged over samples: mean_k 0.5 (pred_k - truth_k)^2."""
    d = np.asarray(pred, float) - np.asarray(truth, float)
    return 0.5 * (d**2).mean(0)
