"""Target-velocity field of L2M2019 (osim-rl ``envs/target/v_tgt_field.py`` semantics), batched.

Difficulty 0: a constant 1.4 m/s forward. Difficulty 1-3: a *sink* at distance r and
heading th from the agent; target velocities point at the sink with an amplitude that
oscillates with the distance d to it (``v_amp_rng`` 0.8-1.8 m/s, random phase ph0):
``amp = hi`` for d > d_sink + 1, ``0.5 (hi - lo) sin(ph0 + 2 pi d / d_sink) + mean`` for
d > 1 m, and that value at 1 m times d within 1 m (d_sink = sink distance when it was
drawn). When the agent stays within 0.3 m of the sink for a random 2-4 s, a new sink is
drawn further along the path (difficulty 1, 2: without end; difficulty 3: 2 targets);
with ``reach_m`` set, coming within ``reach_m`` of it is enough (not in osim-rl: it counts
the targets of a walker that passes them without stopping).
Sink draws: difficulty 1: th = 0 (straight ahead); 2: th in +-90 deg; 3: th in +-180 deg;
r in ``sink_r`` (osim-rl: 5-7 m; paper 000 puts the difficulty-1 target at [5, 0]:
the Walk task defaults to ``sink_r: [5, 5]``, `loco.envs.config.WalkConfig`).

osim-rl tabulates this field on a 0.5 m map (+-20 m around the agent) and interpolates it
bilinearly; here it is evaluated in closed form (the same function, without the
interpolation error or the map border), vectorised over worlds.

The observation is the field sampled on an 11 x 11 grid in the body frame (``spacing``
between points; the issue and paper 000 state 0.5 m, osim-rl's code samples 1 m) and
rotated into the body heading: shape [N, 2, 11, 11], flattened C-order to 242 values.
"""

from __future__ import annotations

import numpy as np

TH_RANGE = {1: (0.0, 0.0), 2: (-np.pi / 2, np.pi / 2), 3: (-np.pi, np.pi)}
N_TARGETS = {0: 0, 1: np.inf, 2: np.inf, 3: 2}
R_TARGET, D_DEC = 0.3, 1.0


class VTgtField:
    """Fields of ``n`` worlds; `reset(idx, pose)`, `update(pose, dt)`, `local(pose)`, `at(xy)`."""

    def __init__(
        self,
        n: int,
        difficulty: int = 1,
        spacing: float = 0.5,
        sink_r: tuple[float, float] = (5.0, 7.0),
        v_amp_rng: tuple[float, float] = (0.8, 1.8),
        rng: np.random.Generator | None = None,
        reach_m: float | None = None,
    ) -> None:
        if difficulty not in (0, 1, 2, 3):
            raise ValueError(f"difficulty must be 0, 1, 2 or 3, got {difficulty}")
        self.n, self.difficulty = n, difficulty
        if reach_m is not None and not reach_m > 0:
            raise ValueError(f"env.target_reach_m must be positive or null, got {reach_m}")
        self.sink_r, self.v_amp_rng = tuple(sink_r), tuple(v_amp_rng)
        self.reach_m = reach_m
        self.rng = rng or np.random.default_rng()
        self.p_sink = np.zeros((n, 2))
        self.d_sink = np.ones(n)
        self.phase0 = np.zeros(n)
        self.path_th = np.zeros(n)
        self.t0_target = np.zeros(n)
        self.t_target = np.zeros(n)
        self.i_target = np.ones(n)
        self.heading_scale = 1.0  # headings drawn from this share of the difficulty's range
        g = (np.arange(11) - 5) * spacing
        gx, gy = np.meshgrid(g, g, indexing="ij")  # [11, 11]; gx = forward offsets
        self.grid = np.stack([gx.ravel(), gy.ravel()]).astype(np.float32)  # [2, 121]

    # ---- creation ------------------------------------------------------------------------
    def _draw(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = TH_RANGE.get(self.difficulty, (0.0, 0.0))
        scale = self.heading_scale  # a heading curriculum's share of the range
        return self.rng.uniform(*self.sink_r, k), self.rng.uniform(lo, hi, k) * scale

    def _new_sink(self, idx: np.ndarray, pose: np.ndarray, r: np.ndarray) -> None:
        th = self.path_th[idx]
        self.p_sink[idx] = self.p_sink[idx] + np.stack([np.cos(th) * r, np.sin(th) * r], 1)
        self.d_sink[idx] = np.maximum(np.linalg.norm(self.p_sink[idx] - pose[:, :2], axis=1),
                                      1e-6)
        self.phase0[idx] = self.rng.uniform(-np.pi, np.pi, len(idx))
        self.t0_target[idx] = self.rng.uniform(2.0, 4.0, len(idx))

    def reset(self, idx: np.ndarray, pose: np.ndarray) -> None:
        """New episode for worlds ``idx`` with the agent at ``pose`` [k, 3] (x, y, yaw)."""
        idx = np.asarray(idx, int)
        self.t_target[idx], self.i_target[idx] = 0.0, 1
        if self.difficulty > 0:
            r, th = self._draw(len(idx))
            self.path_th[idx] = th
            self.p_sink[idx] = pose[:, :2]
            self._new_sink(idx, pose, r)

    def update(self, pose: np.ndarray, dt: float) -> np.ndarray:
        """Advance the target timers; returns the worlds that reached their target."""
        if self.difficulty == 0:
            return np.zeros(self.n, bool)
        dist = np.linalg.norm(self.p_sink - pose[:, :2], axis=1)
        if self.reach_m is None:
            self.t_target = np.where(dist < R_TARGET, self.t_target + dt, 0.0)
            hit = self.t_target > self.t0_target
        else:
            hit = dist < self.reach_m
        hit &= self.i_target <= N_TARGETS[self.difficulty]
        new = hit & (self.i_target < N_TARGETS[self.difficulty])
        if new.any():
            idx = np.flatnonzero(new)
            r, th = self._draw(len(idx))
            self.path_th[idx] += th
            self._new_sink(idx, pose[idx], r)
        self.i_target[hit] += 1
        self.t_target[hit] = 0.0
        return hit

    def reached(self, idx: np.ndarray) -> np.ndarray:
        """Targets worlds ``idx`` reached since their reset."""
        return self.i_target[np.asarray(idx, int)] - 1

    # ---- sampling ------------------------------------------------------------------------
    def _vel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Global target velocity components at points ``x``, ``y`` [N, P] (float32 math)."""
        if self.difficulty == 0:
            return np.full(x.shape, 1.4, np.float32), np.zeros(x.shape, np.float32)
        f32 = np.float32
        dx = self.p_sink[:, 0, None].astype(f32) - x.astype(f32)
        dy = self.p_sink[:, 1, None].astype(f32) - y.astype(f32)
        d = np.sqrt(dx * dx + dy * dy)
        lo, hi = self.v_amp_rng
        wave = np.maximum(d, f32(D_DEC))
        wave *= (2 * np.pi / self.d_sink).astype(f32)[:, None]
        wave += self.phase0.astype(f32)[:, None]
        np.sin(wave, out=wave)
        wave *= f32(0.5 * (hi - lo))
        wave += f32(0.5 * (lo + hi))
        wave *= np.minimum(d, f32(D_DEC))  # within 1 m: the 1 m amplitude times d
        np.copyto(wave, f32(hi), where=d > (self.d_sink + D_DEC).astype(f32)[:, None])
        wave /= np.maximum(d, f32(1e-9))
        dx *= wave
        dy *= wave
        return dx, dy

    def at(self, xy: np.ndarray) -> np.ndarray:
        """Global target velocity [N, ..., 2] at points ``xy`` [N, ..., 2]."""
        pts = xy.reshape(self.n, -1, 2)
        vx, vy = self._vel(pts[..., 0], pts[..., 1])
        return np.stack([vx, vy], -1).reshape(xy.shape).astype(np.float64)

    def local(self, pose: np.ndarray) -> np.ndarray:
        """The body-frame field [N, 2, 11, 11] around ``pose`` [N, 3]."""
        c = np.cos(pose[:, 2])[:, None].astype(np.float32)
        s = np.sin(pose[:, 2])[:, None].astype(np.float32)
        gx, gy = self.grid
        px, py = pose[:, 0, None].astype(np.float32), pose[:, 1, None].astype(np.float32)
        vx, vy = self._vel(c * gx - s * gy + px, s * gx + c * gy + py)
        out = np.empty((self.n, 2, 121), np.float32)
        np.multiply(c, vx, out=out[:, 0])
        out[:, 0] += s * vy
        np.multiply(c, vy, out=out[:, 1])
        out[:, 1] -= s * vx
        return out.reshape(self.n, 2, 11, 11)
