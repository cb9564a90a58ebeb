"""How well a recorded Walk episode follows its targets (paper 000 section 2.1, difficulty 2:
sinks at new headings, re-placed once reached; osim-rl's L2M2019 round 2).

Per episode of a rollout recorded with targets (`loco.analysis.rollout`, ``target_xy`` and
``targets``): the targets reached, the cross-track error (the pelvis's distance from the
line from the previous target, or the start, to the current one: the path a walker that
heads straight for each target would take) and the heading error (the angle between the
pelvis's direction of travel over ``window_s`` and the direction to the current target,
while it moves faster than ``min_speed``).
"""

from __future__ import annotations

import numpy as np

from loco.analysis.rollout import Rollout


def cross_track(xy: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Distance (m) of each pelvis point ``xy`` [T, 2] from the line from the previous
    target (the first point for the first target) to the current ``target`` [T, 2]."""
    xy, target = np.asarray(xy, float), np.asarray(target, float)
    start = np.empty_like(target)
    start[0] = xy[0]
    for t in range(1, len(target)):  # a new target starts where the old one stood
        start[t] = target[t - 1] if np.any(target[t] != target[t - 1]) else start[t - 1]
    seg = target - start
    length = np.maximum(np.linalg.norm(seg, axis=1), 1e-9)
    rel = xy - start
    return np.abs(seg[:, 0] * rel[:, 1] - seg[:, 1] * rel[:, 0]) / length


def heading_error(xy: np.ndarray, target: np.ndarray, dt: float, window_s: float = 0.5,
                  min_speed: float = 0.3) -> np.ndarray:
    """|angle| (deg) between the travel direction xy[t + w] - xy[t] (w = window_s / dt steps)
    and the direction from xy[t] to target[t], at the steps where the pelvis moved faster
    than ``min_speed`` m/s over the window (empty when it never did)."""
    xy, target = np.asarray(xy, float), np.asarray(target, float)
    w = max(1, int(round(window_s / dt)))
    if len(xy) <= w:
        return np.zeros(0)
    move = xy[w:] - xy[:-w]
    want = target[:-w] - xy[:-w]
    fast = np.linalg.norm(move, axis=1) / (w * dt) > min_speed
    ang = np.arctan2(move[:, 1], move[:, 0]) - np.arctan2(want[:, 1], want[:, 0])
    return np.degrees(np.abs((ang + np.pi) % (2 * np.pi) - np.pi))[fast]


def episode_steering(r: Rollout, i: int, max_steps: int | None = None) -> dict:
    """The figures of episode ``i`` of a rollout recorded with targets (module docs)."""
    if "target_xy" not in r.arrays or np.isnan(r.episode("target_xy", i)).all():
        raise ValueError(f"rollout {r.name} has no targets: record it on a Walk task with "
                         "env.difficulty >= 1 (loco.analysis.rollout.record_rollout)")
    xy, tgt = r.episode("ground_xy", i), r.episode("target_xy", i)
    heading = heading_error(xy, tgt, r.dt)
    return {"seconds": len(xy) * r.dt,
            "lasted": max_steps is not None and len(xy) >= max_steps,
            "targets": int(r.episode("targets", i)[-1]),
            "path_m": float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()),
            "cross_track_rms_m": float(np.sqrt(np.mean(cross_track(xy, tgt) ** 2))),
            "heading_err_deg": float(heading.mean()) if len(heading) else np.nan}
