"""Self-paced heading range of the targets (steering; not in paper 000).

``target_heading_adapt: {start, target, rate, raise_below, step, window, min_speed}``: at
difficulty 2 (3) each new target lies at a heading drawn from +-90 (+-180) deg of the last
one; with this the headings are drawn from a share s of that range, s beginning at
``start`` (0: every target straight ahead, difficulty 1's). An episode passes when the mean
cosine between the pelvis's travel direction and the direction to its target, over the steps
where it moves faster than ``min_speed`` upright, reaches ``target`` (0.9: within ~25 deg);
each time a fraction ``rate`` of ``window`` finished episodes pass, s grows by ``step`` up to
1 (and with ``raise_below`` shrinks by ``step`` when fewer pass): the targets turn away from
the walker's straight line only as fast as it learns to follow them. The share is a
`loco.envs.curriculum.SelfPaced` on 1 - s, as the start curriculum's bound is, logged as
``heading_scale``; evaluations draw from the whole range (`for_evaluation`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from loco.envs.curriculum import SelfPaced


@dataclass
class HeadingCurriculum:
    """The share of the heading range targets are drawn from (``1 - pacer.value``), set on
    ``field`` (`loco.envs.vtgt.VTgtField.heading_scale`) each time it moves."""

    pacer: SelfPaced
    field: Any
    min_speed: float = 0.3

    def __post_init__(self) -> None:
        self.pacer.apply = self._apply
        self._apply(self.pacer.value)

    def _apply(self, value: float) -> None:
        self.field.heading_scale = 1.0 - value

    @property
    def scale(self) -> float:
        return 1.0 - self.pacer.value

    def episodes_ended(self, alignment: np.ndarray) -> None:
        """Finished episodes' mean cos(travel direction, direction to the target)."""
        self.pacer.observe(alignment)

    # the curriculum protocol (`loco.envs.curriculum.Curriculum`)
    def metrics(self) -> dict[str, float]:
        return {"heading_scale": self.scale}

    def state_dict(self) -> dict[str, Any]:
        return self.pacer.state_dict()

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.pacer.load_state_dict(state)


def heading_curriculum(cfg: Mapping[str, Any], field: Any) -> HeadingCurriculum:
    """The curriculum of ``cfg.target_heading_adapt`` on ``field`` (module docs)."""
    adapt = dict(cfg["target_heading_adapt"])
    if int(cfg["difficulty"]) < 2:
        raise ValueError(f"env.target_heading_adapt widens the targets' heading range, which "
                         f"difficulty {cfg['difficulty']} does not have: set env.difficulty=2 "
                         "(or 3), or env.target_heading_adapt=null")
    start = float(adapt["start"])
    if not 0.0 <= start <= 1.0:
        raise ValueError(f"env.target_heading_adapt.start={start}: the share of the heading "
                         "range drawn from at first, in [0, 1]")
    below = adapt.get("raise_below")
    try:
        pacer = SelfPaced(value=1.0 - start, floor=0.0, start=1.0 - start,
                          target=float(adapt["target"]), rate=float(adapt["rate"]),
                          raise_below=None if below is None else float(below),
                          step=float(adapt["step"]), window=int(adapt["window"]),
                          metric="heading_scale", label="target heading range (1 - share)")
    except ValueError as e:
        raise ValueError(f"env.target_heading_adapt={adapt}: {e}") from e
    return HeadingCurriculum(pacer, field, float(adapt["min_speed"]))
