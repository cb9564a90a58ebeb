"""N MuJoCo worlds of one model, stepped in one Python loop, with batched state buffers.

`BatchSim` is the one interface that hides the stepping (a MuJoCo Warp/MJX backend would
replace it, see ../shared/DESIGN.md "Scale"). After each control step it copies the raw
state every task needs (``qpos``, ``qvel``, ``act``, actuator force/length/velocity,
``sensordata``, and optionally ``xpos``/``site_xpos``) into preallocated ``[N, ...]`` numpy
buffers, so observations and reward terms are computed vectorised over the worlds.

With ``threads`` > 1 the worlds are stepped in that many contiguous chunks at once, one per
thread: ``mj_step`` releases the GIL, so the chunks' physics runs on as many cores (the
gather's small copies still take the GIL). Each world's result is the same as when stepped
alone; the hook that edits the shared model per world (`before_world`) needs one thread.

Physics instabilities are detected per world without crashing: a non-finite value in the
gathered state, or a MuJoCo warning counter (``data.warning[*].number``: bad qacc, contact
or constraint buffer full, ...) that grew during the step. Such a world is flagged in
``unstable`` (the env ends its episode as truncated) and its buffers are zeroed so no NaN
leaves the simulator.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

# MjData fields a task may ask to gather (all have a leading per-model dimension).
GATHERABLE = (
    "qpos", "qvel", "act", "actuator_force", "actuator_length", "actuator_velocity",
    "sensordata", "xpos", "site_xpos", "qacc",
)


class BatchSim:
    """``n`` `MjData` of one `MjModel`; `step` applies controls and runs `substeps` mj_steps."""

    def __init__(
        self,
        model: mujoco.MjModel,
        n: int,
        control_dt: float = 0.01,
        fields: Sequence[str] = ("qpos", "qvel", "act", "actuator_force", "actuator_length",
                                 "actuator_velocity", "sensordata"),
        max_qvel: float = 200.0,
        threads: int = 1,
    ) -> None:
        if n < 1:
            raise ValueError(f"number of worlds must be >= 1, got {n}")
        self.model, self.n = model, int(n)
        # |qvel| above this (rad/s, m/s) is a blow-up even when MuJoCo raised no warning:
        # such a world once produced a -7e5 episode return on Stand.
        self.max_qvel = float(max_qvel)
        ratio = control_dt / model.opt.timestep
        self.substeps = int(round(ratio))
        if self.substeps < 1 or abs(ratio - self.substeps) > 1e-6:
            raise ValueError(
                f"control_dt={control_dt} is not a multiple of the model timestep "
                f"{model.opt.timestep}"
            )
        self.control_dt = float(control_dt)
        self.datas = [mujoco.MjData(model) for _ in range(self.n)]
        unknown = sorted(set(fields) - set(GATHERABLE))
        if unknown:
            raise ValueError(f"cannot gather MjData fields {unknown}; choose from {GATHERABLE}")
        self.fields = tuple(dict.fromkeys(("qpos", "qvel", "act", *fields)))
        d0 = self.datas[0]
        # qpos, qvel, act come in one mj_getState call into `_state` rows (views in `buf`)
        self._spec = mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL \
            | mujoco.mjtState.mjSTATE_ACT
        self._state = np.zeros((self.n, mujoco.mj_stateSize(model, self._spec)))
        nq, nv = model.nq, model.nv
        self.buf: dict[str, np.ndarray] = {
            "qpos": self._state[:, :nq], "qvel": self._state[:, nq:nq + nv],
            "act": self._state[:, nq + nv:],
        }
        rest = [f for f in self.fields if f not in self.buf]
        self.buf.update({f: np.zeros((self.n, *getattr(d0, f).shape)) for f in rest})
        self._rows = list(self._state)
        # (destination row view, source array) pairs: the rest of the gather is plain copyto.
        self._pairs = [
            [(self.buf[f][i], getattr(d, f)) for f in rest] for i, d in enumerate(self.datas)
        ]
        self._ctrl = [d.ctrl for d in self.datas]
        self._warn_src = [d.warning.number for d in self.datas]
        self._warn = np.zeros((self.n, len(self._warn_src[0])), np.int64)
        self._warn_before = np.zeros_like(self._warn)
        self.ctrl_low = model.actuator_ctrlrange[:, 0].copy()
        self.ctrl_high = model.actuator_ctrlrange[:, 1].copy()
        self.unstable = np.zeros(self.n, bool)
        self.unstable_count = 0
        # called with a world's index just before it steps (per-world model parameters on
        # the shared model, e.g. `loco.envs.assist.Assist.apply_world`); None: no call
        self.before_world: Callable[[int], None] | None = None
        if threads < 1:
            raise ValueError(f"physics threads must be >= 1, got {threads}")
        self.threads = min(int(threads), self.n)
        bounds = np.linspace(0, self.n, self.threads + 1).round().astype(int)
        self._chunks = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        self._pool: ThreadPoolExecutor | None = None  # made at the first threaded step
        self._pool_pid = os.getpid()  # a forked child's copy has no threads: it makes its own

    # ---- stepping ------------------------------------------------------------------------
    def step(self, ctrl: np.ndarray) -> np.ndarray:
        """Apply ``ctrl`` [N, nu] (clipped to the ctrl range), step, gather; return `unstable`."""
        ctrl = np.clip(ctrl, self.ctrl_low, self.ctrl_high)
        if self.threads == 1:
            self._step_range(ctrl, 0, self.n)
        else:
            if self.before_world is not None:
                raise RuntimeError("a per-world model hook (before_world) edits the shared "
                                   "model: step with threads=1")
            if self._pool is None or self._pool_pid != os.getpid():  # none yet, or forked
                self._pool = ThreadPoolExecutor(self.threads - 1, "loco-physics")
                self._pool_pid = os.getpid()
            futures = [self._pool.submit(self._step_range, ctrl, a, b)
                       for a, b in self._chunks[1:]]
            try:
                self._step_range(ctrl, *self._chunks[0])
            finally:  # every chunk has finished before the gathered state is read
                for f in futures:
                    f.result()
        self._check()
        return self.unstable

    def _step_range(self, ctrl: np.ndarray, lo: int, hi: int) -> None:
        """Step and gather worlds lo..hi-1 (one thread's chunk)."""
        model, k, step, copyto = self.model, self.substeps, mujoco.mj_step, np.copyto
        warn, warn_src, ctrls, pairs = self._warn, self._warn_src, self._ctrl, self._pairs
        get_state, spec, rows, datas = mujoco.mj_getState, self._spec, self._rows, self.datas
        before = self.before_world
        for i in range(lo, hi):
            if before is not None:
                before(i)
            d = datas[i]
            copyto(ctrls[i], ctrl[i])
            step(model, d, k)
            get_state(model, d, rows[i], spec)
            for dst, src in pairs[i]:
                copyto(dst, src)
            copyto(warn[i], warn_src[i])

    def close(self) -> None:
        """Stop the physics threads (a later threaded step starts them again)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def _check(self) -> None:
        bad = self._warn.sum(1) > self._warn_before.sum(1)
        bad |= ~np.isfinite(self._state).all(1)
        bad |= np.abs(self.buf["qvel"]).max(1) > self.max_qvel
        self.unstable = bad
        if bad.any():
            self.unstable_count += int(bad.sum())
            self._state[bad] = 0.0
            for b in self.buf.values():
                b[bad] = 0.0
        self._warn_before[:] = self._warn

    # ---- resets --------------------------------------------------------------------------
    def reset_worlds(
        self,
        idx: Sequence[int] | np.ndarray,
        qpos: np.ndarray,
        qvel: np.ndarray | None = None,
        act: np.ndarray | None = None,
    ) -> None:
        """Reset worlds ``idx`` to (qpos, qvel, act) rows, run mj_forward and gather."""
        model = self.model
        for j, i in enumerate(np.asarray(idx, int)):
            d = self.datas[i]
            mujoco.mj_resetData(model, d)
            d.qpos[:] = qpos[j]
            if qvel is not None:
                d.qvel[:] = qvel[j]
            if act is not None and model.na:
                d.act[:] = act[j]
            mujoco.mj_forward(model, d)
            mujoco.mj_getState(model, d, self._rows[i], self._spec)
            for dst, src in self._pairs[i]:
                np.copyto(dst, src)
            np.copyto(self._warn[i], self._warn_src[i])
            self._warn_before[i] = self._warn[i]
        self.unstable[np.asarray(idx, int)] = False
