"""Self-paced curriculum on the start blend (gait initiation; not in paper 000).

``reference_init_blend_adapt: {start, target_m, step, window, focus}`` with
``reference_init_blend: [floor, hi]``: mid-gait starts draw their blend (0 standing, 1 the
reference pose; `loco.envs.tasks.reference_start`) from [lo, hi], lo beginning at ``start``;
a fraction ``focus`` (default 0.5) of them from the frontier band [lo, lo + step] and the
rest from the whole range, so the starts it already walks from stay in the mix (session 21:
training only on near-standing starts unlearnt the cycle). Each time the last ``window``
(10) episodes that began in the band averaged ``target_m`` metres forward or more, lo drops
by ``step`` (0.05), down to ``floor``: the starts move toward standing only as fast as the
walker learns to walk from them (in the spirit of `loco.envs.assist`'s ``adapt``). A resumed
run continues at its checkpoint's lo (``resumed``, set by `loco.loop.run.Run`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

log = logging.getLogger(__name__)
KEYS = {"start", "target_m", "step", "window", "focus", "resumed"}


@dataclass
class BlendCurriculum:
    """The current lower bound ``lo`` of the start blend and the episodes that measure it."""

    lo: float
    floor: float
    hi: float
    target_m: float
    step: float = 0.05
    window: int = 10
    focus: float = 0.5
    forward: list[float] = field(default_factory=list)  # band episodes not yet averaged
    episodes: int = 0  # band episodes counted

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n start blends: a fraction ``focus`` in [lo, lo + step], the rest in [lo, hi]."""
        band = min(self.lo + self.step, self.hi)
        top = np.where(rng.random(n) < self.focus, band, self.hi)
        return self.lo + rng.random(n) * (top - self.lo)

    def episodes_ended(self, blends: np.ndarray, forward: np.ndarray) -> None:
        """Finished episodes' start blends (NaN: not a reference start) and forward metres;
        lowers lo when the band's last ``window`` averaged ``target_m``."""
        band = np.asarray(blends) <= self.lo + self.step + 1e-12  # NaN compares False
        self.forward.extend(float(x) for x in np.asarray(forward)[band])
        self.episodes += int(band.sum())
        while len(self.forward) >= self.window:
            recent, self.forward = self.forward[:self.window], self.forward[self.window:]
            mean = float(np.mean(recent))
            if mean < self.target_m or self.lo <= self.floor:
                continue
            self.lo = round(max(self.floor, self.lo - self.step), 6)
            self.forward = []  # the new band is measured afresh
            log.info("start blend lower bound %.3f (the last %d band episodes averaged %.3g m "
                     "forward; %d band episodes so far)", self.lo, self.window, mean,
                     self.episodes)


def blend_curriculum(cfg: Mapping[str, Any], bounds: tuple[float, float]) -> BlendCurriculum | None:
    """The curriculum of ``cfg.reference_init_blend_adapt`` over ``bounds`` (the
    ``reference_init_blend`` range), None without one."""
    adapt = dict(cfg.get("reference_init_blend_adapt") or {})
    if not adapt:
        return None
    unknown = set(adapt) - KEYS
    if unknown:
        raise KeyError(f"env.reference_init_blend_adapt has unknown keys {sorted(unknown)}; "
                       f"use {sorted(KEYS - {'resumed'})}")
    if "target_m" not in adapt:
        raise KeyError("env.reference_init_blend_adapt needs target_m: the mean metres forward "
                       "of the band's episodes that lowers the bound")
    floor, hi = bounds
    start = float(adapt.get("start", hi))
    out = BlendCurriculum(lo=start, floor=floor, hi=hi, target_m=float(adapt["target_m"]),
                          step=float(adapt.get("step", 0.05)),
                          window=int(adapt.get("window", 10)),
                          focus=float(adapt.get("focus", 0.5)))
    if not floor <= start <= hi:
        raise ValueError(f"env.reference_init_blend_adapt.start={start}: within "
                         f"env.reference_init_blend {list(bounds)} (the bound starts there and "
                         "drops to its low end)")
    if not (out.step > 0 and out.window >= 1 and 0.0 <= out.focus <= 1.0):
        raise ValueError(f"env.reference_init_blend_adapt={adapt}: step > 0, window >= 1, "
                         "focus in [0, 1]")
    if adapt.get("resumed") is not None:
        out.lo = float(np.clip(float(adapt["resumed"]), floor, hi))
    return out
