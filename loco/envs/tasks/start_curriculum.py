"""Self-paced curriculum on a start scale (gait initiation; not in paper 000).

``reference_init_blend_adapt: {start, target_m, rate, raise_below, step, window, focus}`` with
``reference_init_blend: [floor, hi]``: mid-gait starts draw their blend (0 standing, 1 the
reference pose; `loco.envs.tasks.reference_start`) from [lo, hi], lo beginning at ``start``;
a fraction ``focus`` (default 0.5) of them from the frontier band [lo, lo + step] and the
rest from the whole range, so the starts it already walks from stay in the mix (training
only on near-standing starts unlearns the cycle). Each time a fraction ``rate`` (0.5) or
more of the last ``window`` (20) episodes that began in the band went ``target_m`` metres
forward, lo drops by ``step`` (0.05), down to ``floor``; with ``raise_below`` (a fraction)
it rises by ``step`` (up to ``start``) when fewer did: the starts move toward standing only
as fast as the walker learns to walk from them. The bound is a
`loco.envs.curriculum.SelfPaced`, as the assist's ``adapt`` is. A success rate, not the mean
distance: from a start it cannot yet walk from, most episodes fall within 1 m and a few
walk 5 m, and a mean over a small window can pass a 2 m bar by chance. A resumed run
continues at its checkpoint's lo, band-episode count and not yet judged band episodes.

``paces: velocity`` paces the start's velocity scale instead (over the
``reference_init_vel_scale`` range, the blend drawn from its own): a walker that walks from
the reference pose at half speed may still fall from it at rest, so gait initiation is
first of all starting from rest.

``judge_at: [lo, hi]`` judges only band episodes whose other start scale (the blend, with
``paces: velocity``) lies in [lo, hi], while starts are still drawn over its whole range: a
speed curriculum judged over every pose moves on while the standing pose lags; judged at
the standing end it waits for that pose.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from loco.envs.curriculum import SelfPaced

KEYS = {"start", "target_m", "rate", "raise_below", "step", "window", "focus", "paces",
        "judge_at"}


@dataclass
class StartCurriculum:
    """The self-paced lower bound of a start scale (``pacer.value``, `SelfPaced`) over
    [``pacer.floor``, ``hi``], how starts are drawn from it (``focus``) and which finished
    episodes judge it (those that began in the band [lo, lo + step], and with ``judge_at``
    only those whose other start scale lies in that range)."""

    pacer: SelfPaced
    hi: float
    focus: float = 0.5
    paces: str = "blend"  # or "velocity": which start scale lo bounds
    judge_at: tuple[float, float] | None = None  # the other scale's range that is judged

    @property
    def lo(self) -> float:
        return self.pacer.value

    @property
    def step(self) -> float:
        return self.pacer.step

    @property
    def episodes(self) -> int:
        return self.pacer.episodes

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n start scales: a fraction ``focus`` in [lo, lo + step], the rest in [lo, hi]."""
        band = min(self.lo + self.step, self.hi)
        top = np.where(rng.random(n) < self.focus, band, self.hi)
        return self.lo + rng.random(n) * (top - self.lo)

    def judged(self, paced: np.ndarray, other: np.ndarray) -> np.ndarray:
        """The paced scale of starts the curriculum judges, NaN for those whose other scale
        lies outside ``judge_at`` (drawn and trained on, never counted)."""
        if self.judge_at is None:
            return paced
        lo, hi = self.judge_at
        other = np.asarray(other)
        return np.where((other >= lo - 1e-12) & (other <= hi + 1e-12), paced, np.nan)

    def episodes_ended(self, scales: np.ndarray, forward: np.ndarray) -> None:
        """Finished episodes' paced start scales (NaN: not judged) and forward metres: those
        that began in the band judge the bound."""
        scales = np.asarray(scales)
        band = (scales >= self.lo - 1e-12) & (scales <= self.lo + self.step + 1e-12)
        self.pacer.observe(np.asarray(forward)[band])

    # the curriculum protocol (`loco.envs.curriculum.Curriculum`)
    def metrics(self) -> dict[str, float]:
        return self.pacer.metrics()

    def state_dict(self) -> dict[str, Any]:
        return self.pacer.state_dict()

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.pacer.load_state_dict(state)


def blend_curriculum(cfg: Mapping[str, Any],
                     ranges: Mapping[str, tuple[float, float]]) -> StartCurriculum | None:
    """The curriculum of ``cfg.reference_init_blend_adapt`` over the range of the start
    scale it paces (``ranges``: "blend" the ``reference_init_blend`` range, "velocity" the
    ``reference_init_vel_scale`` one), None without one."""
    adapt = {k: v for k, v in dict(cfg["reference_init_blend_adapt"] or {}).items()
             if v is not None}  # null: not set (start: the range's top)
    if not adapt:
        return None
    unknown = set(adapt) - KEYS
    if unknown:
        raise KeyError(f"env.reference_init_blend_adapt has unknown keys {sorted(unknown)}; "
                       f"use {sorted(KEYS)}")
    paces = str(adapt["paces"])
    if paces not in ranges:
        raise ValueError(f"env.reference_init_blend_adapt.paces={paces}: one of "
                         f"{sorted(ranges)} (the start scale whose lower bound it lowers)")
    key = {"blend": "reference_init_blend", "velocity": "reference_init_vel_scale"}[paces]
    if "target_m" not in adapt:
        raise KeyError("env.reference_init_blend_adapt needs target_m: the metres forward a "
                       "band episode must go (a fraction `rate` of them to lower the bound)")
    floor, hi = ranges[paces]
    start = float(adapt.get("start", hi))
    below = adapt.get("raise_below")
    focus = float(adapt["focus"])
    if not floor <= start <= hi:
        raise ValueError(f"env.reference_init_blend_adapt.start={start}: within "
                         f"env.{key} {list(ranges[paces])} (the bound starts there and "
                         "drops to its low end)")
    try:
        if not 0.0 <= focus <= 1.0:
            raise ValueError(f"focus={focus} not a fraction")
        pacer = SelfPaced(value=start, floor=floor, start=start, target=float(adapt["target_m"]),
                          rate=float(adapt["rate"]),
                          raise_below=None if below is None else float(below),
                          step=float(adapt["step"]),
                          window=int(adapt["window"]), afresh=True, metric="blend_lo",
                          label="start speed lower bound" if paces == "velocity"
                          else "start blend lower bound")
    except ValueError as e:
        raise ValueError(f"env.reference_init_blend_adapt={adapt}: step > 0, window >= 1, "
                         "focus, rate and raise_below fractions in [0, 1], raise_below < rate "
                         f"({e})") from e
    out = StartCurriculum(pacer=pacer, hi=hi, focus=focus, paces=paces)
    judge = adapt.get("judge_at")
    if judge is not None:
        judge = tuple(float(x) for x in judge)
        if len(judge) != 2 or not 0.0 <= judge[0] <= judge[1]:
            raise ValueError(f"env.reference_init_blend_adapt.judge_at={list(judge)}: [lo, hi] "
                             "with 0 <= lo <= hi, the range of the other start scale (the "
                             "blend with paces: velocity) whose band episodes are judged")
        out.judge_at = judge
    return out
