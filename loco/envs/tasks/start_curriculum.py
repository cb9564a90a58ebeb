"""Self-paced curriculum on the start blend (gait initiation; not in paper 000).

``reference_init_blend_adapt: {start, target_m, rate, raise_below, step, window, focus}`` with
``reference_init_blend: [floor, hi]``: mid-gait starts draw their blend (0 standing, 1 the
reference pose; `loco.envs.tasks.reference_start`) from [lo, hi], lo beginning at ``start``;
a fraction ``focus`` (default 0.5) of them from the frontier band [lo, lo + step] and the
rest from the whole range, so the starts it already walks from stay in the mix (session 21:
training only on near-standing starts unlearnt the cycle). Each time a fraction ``rate``
(0.5) or more of the last ``window`` (20) episodes that began in the band went ``target_m``
metres forward, lo drops by ``step`` (0.05), down to ``floor``; with ``raise_below`` (a
fraction) it rises by ``step`` (up to ``start``) when fewer did: the starts move toward
standing only as fast as the walker learns to walk from them (in the spirit of
`loco.envs.assist`'s ``adapt``). A success rate, not the mean distance: from a start it
cannot yet walk from, most episodes fall within 1 m and a few walk 5 m, and a mean over a
window of 10 passed a 2 m bar by chance (session 22). A resumed run continues at its
checkpoint's lo, band-episode count and not yet judged band episodes (``resumed``,
``resumed_episodes``, ``resumed_pending``, set by `loco.loop.run.Run`).

``paces: velocity`` paces the start's velocity scale instead (over the
``reference_init_vel_scale`` range, the blend drawn from its own): the 3D walker of session
23 walks from the reference pose at half speed (3 of 10) but falls from it at rest, as from
standing (session 24), so gait initiation is first of all starting from rest.

``judge_at: [lo, hi]`` judges only band episodes whose other start scale (the blend, with
``paces: velocity``) lies in [lo, hi], while starts are still drawn over its whole range: a
speed curriculum judged over every pose moved on while the standing pose lagged (session 25,
`benchmarks/results/walk_push_speed.md`); judged at the standing end it waits for that pose.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

log = logging.getLogger(__name__)
RESUME = {"resumed", "resumed_episodes", "resumed_pending"}  # set by Run at resume, not users
KEYS = ({"start", "target_m", "rate", "raise_below", "step", "window", "focus", "paces",
         "judge_at"} | RESUME)


@dataclass
class BlendCurriculum:
    """The current lower bound ``lo`` of the start blend and the episodes that measure it."""

    lo: float
    floor: float
    hi: float
    target_m: float
    rate: float = 0.5
    raise_below: float | None = None
    start: float = 1.0  # raises stop here
    step: float = 0.05
    window: int = 20
    focus: float = 0.5
    paces: str = "blend"  # or "velocity": which start scale lo bounds
    judge_at: tuple[float, float] | None = None  # the other scale's range that is judged
    forward: list[float] = field(default_factory=list)  # band episodes not yet judged
    episodes: int = 0  # band episodes counted

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n start blends: a fraction ``focus`` in [lo, lo + step], the rest in [lo, hi]."""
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

    def episodes_ended(self, blends: np.ndarray, forward: np.ndarray) -> None:
        """Finished episodes' start blends (NaN: not a reference start) and forward metres;
        lowers lo when ``rate`` of the band's last ``window`` went ``target_m`` (raises it
        below ``raise_below``)."""
        blends = np.asarray(blends)
        band = (blends >= self.lo - 1e-12) & (blends <= self.lo + self.step + 1e-12)
        self.forward.extend(float(x) for x in np.asarray(forward)[band])  # NaN: never in
        self.episodes += int(band.sum())
        while len(self.forward) >= self.window:
            recent, self.forward = self.forward[:self.window], self.forward[self.window:]
            frac, before = float(np.mean(np.asarray(recent) >= self.target_m)), self.lo
            if frac >= self.rate:
                self.lo = round(max(self.floor, self.lo - self.step), 6)
            elif self.raise_below is not None and frac < self.raise_below:
                self.lo = round(min(self.start, self.lo + self.step), 6)
            if self.lo == before:
                continue
            self.forward = []  # the new band is judged afresh
            log.info("start %s lower bound %.3f (%.0f%% of the last %d band episodes went "
                     "%.3g m forward; %d band episodes so far)",
                     "speed" if self.paces == "velocity" else "blend", self.lo, 100 * frac,
                     self.window, self.target_m, self.episodes)


def blend_curriculum(cfg: Mapping[str, Any],
                     ranges: Mapping[str, tuple[float, float]]) -> BlendCurriculum | None:
    """The curriculum of ``cfg.reference_init_blend_adapt`` over the range of the start
    scale it paces (``ranges``: "blend" the ``reference_init_blend`` range, "velocity" the
    ``reference_init_vel_scale`` one), None without one."""
    adapt = dict(cfg.get("reference_init_blend_adapt") or {})
    if not adapt:
        return None
    unknown = set(adapt) - KEYS
    if unknown:
        raise KeyError(f"env.reference_init_blend_adapt has unknown keys {sorted(unknown)}; "
                       f"use {sorted(KEYS - RESUME)}")
    paces = str(adapt.get("paces", "blend"))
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
    out = BlendCurriculum(lo=start, floor=floor, hi=hi, target_m=float(adapt["target_m"]),
                          rate=float(adapt.get("rate", 0.5)),
                          raise_below=None if below is None else float(below), start=start,
                          step=float(adapt.get("step", 0.05)),
                          window=int(adapt.get("window", 20)),
                          focus=float(adapt.get("focus", 0.5)), paces=paces)
    judge = adapt.get("judge_at")
    if judge is not None:
        judge = tuple(float(x) for x in judge)
        if len(judge) != 2 or not 0.0 <= judge[0] <= judge[1]:
            raise ValueError(f"env.reference_init_blend_adapt.judge_at={list(judge)}: [lo, hi] "
                             "with 0 <= lo <= hi, the range of the other start scale (the "
                             "blend with paces: velocity) whose band episodes are judged")
        out.judge_at = judge
    if not floor <= start <= hi:
        raise ValueError(f"env.reference_init_blend_adapt.start={start}: within "
                         f"env.{key} {list(ranges[paces])} (the bound starts there and "
                         "drops to its low end)")
    fractions = [out.focus, out.rate] + ([] if below is None else [out.raise_below])
    if not (out.step > 0 and out.window >= 1 and all(0.0 <= f <= 1.0 for f in fractions)
            and (below is None or out.raise_below < out.rate)):
        raise ValueError(f"env.reference_init_blend_adapt={adapt}: step > 0, window >= 1, "
                         "focus, rate and raise_below fractions in [0, 1], raise_below < rate")
    if adapt.get("resumed") is not None:
        out.lo = float(np.clip(float(adapt["resumed"]), floor, hi))
        out.episodes = int(adapt.get("resumed_episodes") or 0)
        out.forward = [float(x) for x in adapt.get("resumed_pending") or []]
    return out
