"""The L2M2019 target-velocity field exactly as osim-rl computes it, batched over worlds.

`loco.envs.vtgt.VTgtField` evaluates the sink field in closed form. osim-rl
(``envs/target/v_tgt_field.py``) instead tabulates it on a 0.5 m map of +-20 m around where
the agent was when the current sink was drawn (the origin at reset), and reads it back
through SciPy's linear ``interp2d`` (a bilinear spline), clamped to the map's edge outside
it. `MapField` does the same: same map, same amplitude rule per map node, the same bilinear
reading and clamping, in float64, and the same order of random draws (distance, heading,
then phase and hold time) so that a run seeded alike draws the same sinks. The observation
grid is osim-rl's: 11 x 11 points 1 m apart (``field_spacing`` 1.0).
"""

from __future__ import annotations

import numpy as np

from loco.envs.vtgt import D_DEC, N_TARGETS, VTgtField

HALF = 20.0  # m: the map spans +-HALF around its centre
RES = 2  # map nodes per metre (osim-rl's res_map)
NODES = int(2 * HALF * RES) + 1  # 81


class MapField(VTgtField):
    """osim-rl's tabulated field; `reset`, `update`, `local`, `at` as `VTgtField`'s."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.grid = self.grid.astype(np.float64)
        self.centre = np.zeros((self.n, 2))  # map centre per world
        self.map_v = np.zeros((self.n, 2, NODES, NODES))  # [N, (vx, vy), ix, iy]
        offsets = np.arange(-HALF * RES, HALF * RES + 1) / RES  # osim-rl's mgrid / res
        self._offsets = offsets

    def _nodes(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map node coordinates [k, NODES] in x and in y of worlds ``idx``."""
        return (self._offsets[None] + self.centre[idx, 0, None],
                self._offsets[None] + self.centre[idx, 1, None])

    def _tabulate(self, idx: np.ndarray) -> None:
        """osim-rl ``VTgtSink.create_vtgt_sink``: unit vectors to the sink times the amplitude
        of ``_set_sink_vtgt_amp`` at every node."""
        if self.difficulty == 0:
            self.map_v[idx, 0], self.map_v[idx, 1] = 1.4, 0.0
            return
        xs, ys = self._nodes(idx)
        dx = self.p_sink[idx, 0, None, None] - xs[:, :, None]  # [k, ix, iy]
        dy = self.p_sink[idx, 1, None, None] - ys[:, None, :]
        d = np.sqrt(dx * dx + dy * dy)
        lo, hi = self.v_amp_rng
        d_sink = self.d_sink[idx, None, None]
        ph0 = self.phase0[idx, None, None]
        wave = 0.5 * (hi - lo) * np.sin(ph0 + d / d_sink * 2 * np.pi) + 0.5 * (lo + hi)
        near = 0.5 * (hi - lo) * np.sin(ph0 + D_DEC / d_sink * 2 * np.pi) + 0.5 * (lo + hi)
        amp = np.where(d > d_sink + D_DEC, hi, np.where(d > D_DEC, wave, d * near))
        with np.errstate(invalid="ignore", divide="ignore"):  # a node on the sink: NaN,
            self.map_v[idx, 0] = amp * dx / d                   # as osim-rl's 0/0
            self.map_v[idx, 1] = amp * dy / d

    # ---- creation: osim-rl recentres the map where the agent is when a sink is drawn -----
    def reset(self, idx: np.ndarray, pose: np.ndarray) -> None:
        idx = np.asarray(idx, int)
        self.centre[idx] = pose[:, :2]
        super().reset(idx, pose)
        self._tabulate(idx)

    def update(self, pose: np.ndarray, dt: float) -> np.ndarray:
        before = self.i_target.copy()
        hit = super().update(pose, dt)
        new = hit & (before < N_TARGETS[self.difficulty])  # a new sink was drawn
        if new.any():
            idx = np.flatnonzero(new)
            self.centre[idx] = pose[idx, :2]
            self._tabulate(idx)
        return hit

    # ---- sampling: bilinear on the map, clamped to its edge -----------------------------
    def _vel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Global target velocity at points ``x``, ``y`` [N, P] (float64)."""
        n = self.n
        fx = (np.clip(x - self.centre[:, 0, None], -HALF, HALF) + HALF) * RES
        fy = (np.clip(y - self.centre[:, 1, None], -HALF, HALF) + HALF) * RES
        ix = np.minimum(np.floor(fx).astype(np.int64), NODES - 2)
        iy = np.minimum(np.floor(fy).astype(np.int64), NODES - 2)
        tx, ty = fx - ix, fy - iy
        w = np.arange(n)[:, None]
        out = []
        for c in (0, 1):
            m = self.map_v[:, c]
            v00, v10 = m[w, ix, iy], m[w, ix + 1, iy]
            v01, v11 = m[w, ix, iy + 1], m[w, ix + 1, iy + 1]
            out.append((1 - tx) * ((1 - ty) * v00 + ty * v01) + tx * ((1 - ty) * v10 + ty * v11))
        return out[0], out[1]

    def local(self, pose: np.ndarray) -> np.ndarray:
        """The body-frame field [N, 2, 11, 11] around ``pose`` [N, 3] (osim-rl
        ``get_vtgt_field_local``: query points rotated by the yaw, velocities back by -yaw)."""
        th = pose[:, 2, None]
        c, s = np.cos(th), np.sin(th)
        gx, gy = self.grid
        vx, vy = self._vel(c * gx - s * gy + pose[:, 0, None], s * gx + c * gy + pose[:, 1, None])
        cm, sm = np.cos(-th), np.sin(-th)
        return np.stack([cm * vx - sm * vy, sm * vx + cm * vy], 1).reshape(self.n, 2, 11, 11)
