"""Fibre force, length and velocity of MuJoCo muscles, as osim-rl observes OpenSim's.

osim-rl's L2M2019 observation holds, per muscle, fibre force / Fmax, fibre length / l_opt
and fibre velocity / l_opt (``osim/env/osim.py``, ``get_observation_dict``). MuJoCo's
muscle is a rigid-tendon actuator on the musculotendon (MTU) length, so those quantities
are computed from it with the OpenSim parameters (``assets/models/reference/
l2m2019_fibres.json``, `loco.assets_build.fibre_table`) and a constant-thickness pennation
(Thelen 2003; OpenSim's ``MuscleFixedWidthPennationModel``), with the tendon at its slack
length:

- along-tendon fibre projection ``x = l_mtu - l_slack`` (at least ``MIN_PROJECTION`` l_opt),
  thickness ``h = l_opt sin(alpha_opt)``, fibre length ``l_f = sqrt(x^2 + h^2)``,
  ``cos(alpha) = x / l_f``;
- fibre velocity ``v_f = v_mtu cos(alpha)`` (d l_f / dt with a rigid tendon);
- fibre force ``F_f = F_tendon / cos(alpha)``, ``F_tendon = -actuator_force`` (N, pulling).

With the tendon unloaded these are OpenSim's values (rect_fem at osim-rl's INIT_POSE:
0.762 l_opt, as osim-rl reports it); under load OpenSim's elastic tendon stretches and its
fibres are shorter than these by the tendon strain.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from loco.paths import assets_dir

MIN_PROJECTION = 0.01  # x >= 0.01 l_opt: a fibre never folds past perpendicular to its tendon


def default_table() -> Path:
    return assets_dir() / "models" / "reference" / "l2m2019_fibres.json"


class FibreState:
    """Per-actuator parameters of ``names`` (actuator names; a name absent from the table
    reads 0); `compute(length, velocity, force)` gives the normalised [N, k] quantities."""

    def __init__(self, names: Sequence[str], table: str | Path | None = None) -> None:
        path = Path(table) if table else default_table()
        muscles = json.loads(path.read_text())["muscles"]
        missing = [n for n in names if n not in muscles]
        if missing:
            raise KeyError(f"{path} has no fibre parameters for muscles {missing}; "
                           "regenerate it with loco.assets_build.fibre_table from the body's "
                           "OpenSim model, or set env.muscle_obs=mtu")
        p = np.array([[muscles[n][k] for k in ("fmax", "l_opt", "l_slack", "pennation")]
                      for n in names]).reshape(-1, 4)
        self.fmax, self.l_opt, self.l_slack, alpha = p.T
        self.h = self.l_opt * np.sin(alpha)

    def compute(self, length: np.ndarray, velocity: np.ndarray, force: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F_f / Fmax, l_f / l_opt, v_f / l_opt) from MTU length (m), MTU velocity (m/s)
        and MuJoCo actuator force (N, negative when pulling), all [N, k]."""
        x = np.maximum(length - self.l_slack, MIN_PROJECTION * self.l_opt)
        lf = np.sqrt(x * x + self.h * self.h)
        cos_a = x / lf
        return (-force / cos_a / self.fmax, lf / self.l_opt, velocity * cos_a / self.l_opt)
