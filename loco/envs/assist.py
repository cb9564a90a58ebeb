"""Training assist: springs and dampers on named joints, a virtual helper for learning.

``env.assist: {scale: s, stiffness: {joint: k}, damping: {joint: c}}`` adds s*k (N/m or
N m/rad, toward the joint's spring reference, 0 for the L2M root and hip joints) and s*c
(N s/m or N m s/rad) to the compiled model. On the pelvis's sideways and yaw joints and the
hip adductions it holds the 3D body nearly planar, so that a gait learnt on the planar twin
can walk in 3D while lateral balance is learnt; a list of runs that lowers ``scale`` to 0,
each starting from the last (``algo.pretrained``), removes it: the assistive-force
curriculum of Yu, Turk & Liu 2018 ("Learning symmetric and low-energy locomotion", ACM TOG
37(4)); or ``adapt`` lowers it within one run as the episodes get long (`Assist`).
``draw: [lo, hi]`` gives each episode its own assist, ``scale`` times a factor drawn
uniformly from [lo, hi] at the world's reset (domain randomisation over the support: the
policy, which does not observe it, must walk under weak springs too). ``fade_s: T`` lets
each episode's assist fade linearly from its full value at the reset to none at T seconds: a
helper for gait initiation only (from standing a walker may lift a foot without first
shifting its weight over the other and fall sideways; trained under such a help, a walker
can come to depend on it). Not in paper 000;
results under an assist are not results of the unassisted body.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from loco.envs.curriculum import SelfPaced

KEYS = {"scale", "stiffness", "damping", "adapt", "draw", "fade_s"}
ADAPT_KEYS = {"target_steps", "target_m", "step", "window", "raise_below"}


@dataclass
class Assist:
    """The springs and dampers added to ``model`` (per joint / dof, at scale 1) and the
    scale they are at; with ``adapt`` (``target_steps``, ``step``, ``window``) a
    `loco.envs.curriculum.SelfPaced` lowers the scale by ``step`` each time the last
    ``window`` finished episodes of this env average ``target_steps`` control steps or more
    (logged to the run's train.log), and with ``raise_below`` raises it by ``step`` (up to
    its start) when they average fewer: the assist then stays where the policy can just
    walk. With ``target_m`` instead, the measure is the metres an episode's pelvis moved
    forward (walk tasks; ``raise_below`` in metres too): under the springs a policy can stay
    up for the whole episode without walking, and that should not lower the assist. As a
    curriculum (`metrics`, `state_dict`, `load_state_dict`) a resumed run's training env
    continues at its checkpoint's scale."""

    model: mujoco.MjModel
    stiffness: np.ndarray  # [njnt] added stiffness at scale 1
    damping: np.ndarray  # [nv] added damping at scale 1
    base: tuple[np.ndarray, np.ndarray]  # the model's own stiffness and damping
    scale: float
    pacer: SelfPaced | None = None  # the self-paced schedule of ``adapt``, if any
    by_distance: bool = False  # ``adapt.target_m``: paced by forward metres, not steps
    draw: tuple[float, float] | None = None  # per episode: scale * U(lo, hi)
    factor: np.ndarray = field(default_factory=lambda: np.ones(0))  # per world, with draw
    fade_s: float | None = None  # seconds over which each episode's assist fades to 0
    fade: np.ndarray = field(default_factory=lambda: np.ones(0))  # per world, with fade_s

    @property
    def per_world(self) -> bool:
        """Whether worlds differ in their springs (``draw`` or ``fade_s``): `apply_world`
        must then run before each world steps."""
        return self.draw is not None or self.fade_s is not None

    def draw_worlds(self, idx: np.ndarray, n: int, rng: np.random.Generator) -> None:
        """New episodes in worlds ``idx`` (of ``n``): each draws its factor of ``scale``."""
        if not self.per_world:
            return
        if len(self.factor) != n:
            self.factor, self.fade = np.ones(n), np.ones(n)
        if self.draw is not None:
            self.factor[idx] = rng.uniform(*self.draw, len(idx))
        self.fade[idx] = 1.0
        self._world_rows()

    def fade_worlds(self, seconds: np.ndarray) -> None:
        """With ``fade_s``: each world's assist at ``seconds`` into its episode, 1 - t / T
        of its full value (0 from T on); called before every control step."""
        if self.fade_s is None or len(self.fade) != len(seconds):
            return
        fade = np.clip(1.0 - np.asarray(seconds, float) / self.fade_s, 0.0, 1.0)
        if not np.array_equal(fade, self.fade):
            self.fade = fade
            self._world_rows()

    def _world_rows(self) -> None:
        """Each world's stiffness and damping values on the assisted joints (computed at
        draws, fades and scale changes, so `apply_world` on the step path only copies)."""
        s = self.scale * (self.factor * self.fade)[:, None]
        self._rows = (self.base[0][self._j] + s * self.stiffness[self._j],
                      self.base[1][self._d] + s * self.damping[self._d])

    def apply_world(self, i: int) -> None:
        """Set the shared model's springs to world ``i``'s assist (`BatchSim.before_world`,
        just before that world steps); before the first draw, the plain scale."""
        if i < len(self.factor):
            self.model.jnt_stiffness[self._j] = self._rows[0][i]
            self.model.dof_damping[self._d] = self._rows[1][i]

    def __post_init__(self) -> None:
        self._j, self._d = np.flatnonzero(self.stiffness), np.flatnonzero(self.damping)

    def set_scale(self, scale: float) -> None:
        self.scale = max(0.0, float(scale))
        self.model.jnt_stiffness[:] = self.base[0] + self.scale * self.stiffness
        self.model.dof_damping[:] = self.base[1] + self.scale * self.damping
        if len(self.factor):
            self._world_rows()

    def episodes_ended(self, lengths: np.ndarray, forward: np.ndarray | None = None) -> None:
        """Finished episodes' lengths (control steps) and forward metres (needed with
        ``target_m``) judge the scale (with ``adapt``)."""
        if self.pacer is None:
            return
        if self.by_distance and forward is None:
            raise ValueError("env.assist.adapt.target_m needs the episodes' forward "
                             "distances, which this task does not measure; use target_steps")
        self.pacer.observe(forward if self.by_distance else np.asarray(lengths, float))

    # the curriculum protocol (`loco.envs.curriculum.Curriculum`)
    def metrics(self) -> dict[str, float]:
        return {"assist_scale": self.scale}

    def state_dict(self) -> dict[str, Any]:
        return self.pacer.state_dict() if self.pacer is not None else {"value": self.scale}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if self.pacer is not None:
            self.pacer.load_state_dict(state)


def apply_assist(model: mujoco.MjModel, assist: Mapping[str, Any] | None) -> Assist | None:
    """Add the assist's joint stiffness and damping to ``model`` in place; the `Assist`
    (None without one)."""
    if not assist:
        return None
    unknown = set(assist) - KEYS
    if unknown:
        raise KeyError(f"env.assist has unknown keys {sorted(unknown)}; use {sorted(KEYS)}")
    scale = float(assist["scale"])
    if scale < 0:
        raise ValueError(f"env.assist.scale={scale}: a factor >= 0 (0 turns the assist off)")
    k, c = np.zeros(model.njnt), np.zeros(model.nv)
    for kind in ("stiffness", "damping"):
        for name, value in dict(assist[kind]).items():
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, str(name))
            if j < 0:
                raise KeyError(f"env.assist.{kind}: the model has no joint {name!r}; name "
                               "one of its joints (e.g. pelvis_list, hip_adduction_r)")
            if float(value) < 0:
                raise ValueError(f"env.assist.{kind}.{name}={value}: must be >= 0")
            if kind == "stiffness":
                k[j] += float(value)
            else:
                c[model.jnt_dofadr[j]] += float(value)
    adapt = {k: v for k, v in dict(assist["adapt"] or {}).items() if v is not None}
    if set(adapt) - ADAPT_KEYS:
        raise KeyError(f"env.assist.adapt has unknown keys {sorted(set(adapt) - ADAPT_KEYS)}; "
                       f"use {sorted(ADAPT_KEYS)}")
    out = Assist(model, k, c, (model.jnt_stiffness.copy(), model.dof_damping.copy()), scale)
    if adapt:
        if ("target_steps" in adapt) == ("target_m" in adapt):
            raise KeyError(f"env.assist.adapt={adapt}: give one of target_steps (mean "
                           "episode length) or target_m (mean forward metres)")
        out.by_distance = "target_m" in adapt
        below = adapt.get("raise_below")
        try:
            out.pacer = SelfPaced(
                value=scale, floor=0.0, start=scale,
                target=float(adapt["target_m" if out.by_distance else "target_steps"]),
                raise_below=None if below is None else float(below),
                step=float(adapt["step"]), window=int(adapt["window"]),
                afresh=False, metric="assist_scale", label="assist scale",
                apply=out.set_scale)
        except ValueError as e:
            raise ValueError(f"env.assist.adapt={adapt}: step > 0 and window >= 1 ({e})") from e
    draw = assist["draw"]
    if draw is not None:
        lo, hi = (float(x) for x in draw)
        if not 0.0 <= lo <= hi:
            raise ValueError(f"env.assist.draw={draw}: [lo, hi] with 0 <= lo <= hi, the range "
                             "of each episode's factor of env.assist.scale")
        out.draw = (lo, hi)
    fade = assist["fade_s"]
    if fade is not None:
        if not float(fade) > 0:
            raise ValueError(f"env.assist.fade_s={fade}: seconds > 0 over which each "
                             "episode's assist fades out (leave it out for a constant assist)")
        out.fade_s = float(fade)
    out.set_scale(scale)
    return out
