"""The body's muscles pooled into the 11 L2M muscles per leg (the tasks' observation layout).

Each L2M group (HAB, HAD, HFL, GLU, HAM, RF, VAS, BFSH, GAS, SOL, TA; osim-rl L2M2019) reads
the peak-force (F0) weighted mean of its actuators' values: for normalised force that is
sum(F) / sum(F0), what a single muscle of peak force sum(F0) would report; length,
velocity and activation take the same weights, so a strong muscle counts as much as it
pulls. A group of one actuator reads that actuator's value exactly; an empty one reads 0.
Which actuators form a group: the body YAML's ``muscle_groups``, else the actuator of the
group's L2M2019 name (``abd_r`` ... ``tib_ant_l``; `loco.envs.body`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from loco.envs.body import BodySpec
from loco.envs.body_keys import GROUPS_EXAMPLE, L2M_GROUPS, L2M_MUSCLE_NAMES, SIDES


def take(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Columns ``idx`` of ``x`` with -1 reading 0."""
    if idx.min() >= 0:
        return x.take(idx, axis=1)
    out = x.take(np.maximum(idx, 0), axis=1)
    out[:, idx < 0] = 0.0
    return out


class GroupTable:
    """Per-group weighted means [N, G] of columns of an [N, K] array (see module docs)."""

    def __init__(self, members: list[list[int]], weights: list[list[float]]) -> None:
        k = max((len(m) for m in members), default=1)
        if k <= 1:  # one column per group: a plain gather
            self.idx = np.array([m[0] if m else -1 for m in members], int)
            self.w = None
            return
        self.idx = np.zeros((len(members), k), int)
        self.w = np.zeros((len(members), k))
        for g, (m, w) in enumerate(zip(members, weights)):
            self.idx[g, :len(m)] = m
            self.w[g, :len(m)] = np.asarray(w, float) / np.sum(w)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.w is None:
            return take(x, self.idx)
        g, k = self.idx.shape
        return np.einsum("ngk,gk->ng", x.take(self.idx.ravel(), axis=1).reshape(-1, g, k),
                         self.w)


def group_actuators(body: BodySpec) -> tuple[dict[str, list[list[int]]], list[str]]:
    """Per side, the actuator ids of each L2M group, and the problems (one line each)."""
    m = body.model
    ids = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in body.muscles}
    groups = getattr(body, "muscle_groups", None)
    out: dict[str, list[list[int]]] = {}
    if groups is not None:  # validated by load_body: known names, each in one group
        for side in SIDES:
            out[side] = [[ids[n] for n in groups[side].get(g, [])] for g in L2M_GROUPS]
        return out, []
    for side in SIDES:
        out[side] = []
        for name in L2M_MUSCLE_NAMES:
            a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_{side}")
            out[side].append([a] if a >= 0 else [])
    l2m = {f"{n}_{s}" for n in L2M_MUSCLE_NAMES for s in SIDES}
    unmapped = [n for n in body.muscles if n not in l2m]
    if unmapped:
        names = ", ".join(unmapped[:6]) + (", ..." if len(unmapped) > 6 else "")
        return out, [f"muscle_groups: muscles {names} ({len(unmapped)} of {len(body.muscles)}) "
                     "have no L2M2019 name "
                     "(abd_r ... tib_ant_l), so no observation would see them; map each to "
                     f"a group, e.g. {GROUPS_EXAMPLE}"]
    return out, []


def peak_forces(model: mujoco.MjModel) -> np.ndarray:
    """F0 per actuator (the compiled muscle's peak force; 1 for other actuators)."""
    f0 = np.ones(model.nu)
    for a in range(model.nu):
        if model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_MUSCLE:
            f0[a] = model.actuator_gainprm[a, 2]
    return f0
