"""Self-paced curricula: one controller for every knob a training env paces.

`SelfPaced` holds the current value of one knob (the training assist's scale, the start
blend's or start speed's lower bound) and the finished episodes that judge it. Each time
``window`` episodes have been measured, the value drops by ``step`` toward ``floor`` when
they pass (their mean measure reaches ``target``, or with ``rate`` a fraction ``rate`` of
them reach it), and with ``raise_below`` rises by ``step`` (up to ``start``) when the mean,
or the fraction, falls below it: the knob moves only as fast as the policy learns (the
assistive-force curriculum of Yu, Turk & Liu 2018, ACM TOG 37(4), paced by the learner).

A task lists what it paces in ``Task.curricula`` (name -> an object with `metrics`,
`state_dict`, `load_state_dict`); the training loop logs, checkpoints and restores them by
name and knows none of them (`env_curricula`, `load_curricula`).
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

log = logging.getLogger(__name__)


class Curriculum(Protocol):
    """What the loop needs of anything an env paces."""

    def metrics(self) -> dict[str, float]: ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: Mapping[str, Any]) -> None: ...


@dataclass
class SelfPaced:
    """A value lowered (and maybe raised) in steps as windows of finished episodes pass."""

    value: float  # the knob now
    floor: float  # lowest value (where the curriculum ends)
    start: float  # highest value: raises stop here
    target: float  # an episode's measure that counts as passing
    rate: float | None = None  # fraction of a window that must pass; None: the window's mean
    raise_below: float | None = None  # mean (or fraction) under which the value rises
    step: float = 0.05
    window: int = 20
    afresh: bool = True  # drop the episodes not yet judged when the value changes
    metric: str = "value"  # its metrics.csv column
    label: str = "curriculum"  # its name in train.log
    pending: list[float] = field(default_factory=list)  # measured, not yet judged
    episodes: int = 0  # episodes measured in all
    apply: Callable[[float], None] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        fractions = [] if self.rate is None else [self.rate]
        if self.rate is not None and self.raise_below is not None:
            fractions.append(self.raise_below)
        if not (self.step > 0 and self.window >= 1 and all(0.0 <= f <= 1.0 for f in fractions)):
            raise ValueError(f"{self.label}: step={self.step} > 0, window={self.window} >= 1, "
                             "rate and raise_below fractions in [0, 1]")
        if self.rate is not None and self.raise_below is not None and (
                self.raise_below >= self.rate):
            raise ValueError(f"{self.label}: raise_below={self.raise_below} must be below "
                             f"rate={self.rate} (else one window could both lower and raise)")

    def judge(self, measures: np.ndarray) -> float:
        """A window's statistic: the fraction reaching ``target`` (with ``rate``), else the mean."""
        measures = np.asarray(measures, float)
        return float(np.mean(measures >= self.target) if self.rate is not None
                     else np.mean(measures))

    def observe(self, measures: np.ndarray) -> None:
        """Measures of finished episodes (NaN: never judged); moves the value per window."""
        values = [float(x) for x in np.asarray(measures, float).ravel()]
        self.pending.extend(values)
        self.episodes += len(values)
        bar = self.target if self.rate is None else self.rate
        while len(self.pending) >= self.window:
            recent, self.pending = self.pending[:self.window], self.pending[self.window:]
            stat, before = self.judge(np.asarray(recent)), self.value
            if stat >= bar:
                self._set(max(self.floor, self.value - self.step))
            elif self.raise_below is not None and stat < self.raise_below:
                self._set(min(self.start, self.value + self.step))
            if self.value == before:
                continue
            if self.afresh:
                self.pending = []  # the new value is judged afresh
            log.info("%s %.3f (the last %d episodes: %s %.4g; %d episodes so far)",
                     self.label, self.value, self.window,
                     "mean" if self.rate is None else f"share >= {self.target:g}", stat,
                     self.episodes)

    def _set(self, value: float) -> None:
        self.value = round(float(value), 6)
        if self.apply is not None:
            self.apply(self.value)

    def metrics(self) -> dict[str, float]:
        return {self.metric: self.value}

    def state_dict(self) -> dict[str, Any]:
        return {"value": self.value, "episodes": self.episodes, "pending": list(self.pending)}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Continue at a checkpoint's value (clipped to [floor, start]) and counts."""
        lo, hi = min(self.floor, self.start), max(self.floor, self.start)
        self._set(float(np.clip(float(state["value"]), lo, hi)))
        self.episodes = int(state.get("episodes", 0))
        self.pending = [float(x) for x in state.get("pending", [])]


def env_curricula(env: Any) -> dict[str, Curriculum]:
    """The curricula of an in-process env's task (through its transforms), {} if none."""
    while env is not None and not hasattr(env, "task") and hasattr(env, "base_env"):
        env = env.base_env
    return dict(getattr(getattr(env, "task", None), "curricula", None) or {})


def load_curricula(env: Any, state: Mapping[str, Mapping[str, Any]] | None) -> None:
    """Restore the named curricula of ``env`` (a resumed run's, from its checkpoint)."""
    for name, cur in env_curricula(env).items():
        if state and name in state:
            cur.load_state_dict(state[name])


def curricula_state(extra: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The curricula state a checkpoint's ``extra`` holds; checkpoints written before the
    named protocol kept ``assist_scale`` and ``blend_lo`` / ``blend_episodes`` /
    ``blend_pending`` instead."""
    if "curricula" in extra:
        return {k: dict(v) for k, v in extra["curricula"].items()}
    out: dict[str, dict[str, Any]] = {}
    if "assist_scale" in extra:
        out["assist"] = {"value": float(extra["assist_scale"])}
    if "blend_lo" in extra:
        out["start"] = {"value": float(extra["blend_lo"]),
                        "episodes": int(extra.get("blend_episodes", 0)),
                        "pending": list(extra.get("blend_pending", []))}
    return out


# Env config keys that pace training (dropped for evaluations, which measure at fixed
# settings) and that need an in-process env for the loop to track them.
TRAINING_ONLY = (("assist", "adapt"), ("assist", "draw"), ("reference_init_blend_adapt",),
                 ("target_heading_adapt",))


def paced_keys(env_cfg: Mapping[str, Any]) -> list[str]:
    """The self-paced settings an env config turns on (dotted keys)."""
    out = []
    for path in TRAINING_ONLY:
        node: Any = env_cfg
        for k in path:
            node = node.get(k) if isinstance(node, Mapping) else None
        if node and path[-1] != "draw":
            out.append("env." + ".".join(path))
    return out


def for_evaluation(env_cfg: dict) -> dict:
    """``env_cfg`` without what only training uses (self-paced schedules, per-episode
    draws of the assist): evaluations measure at fixed settings."""
    out = copy.deepcopy(dict(env_cfg))
    for path in TRAINING_ONLY:
        node = out
        for k in path[:-1]:
            node = node.get(k) if isinstance(node, dict) else None
        if isinstance(node, dict):
            node.pop(path[-1], None)
    return out
