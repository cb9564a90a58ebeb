"""Foot contact parameters set on the compiled model (``env.foot_contact``; not in the papers).

``foot_contact: {condim: 4, friction: [0.8, 0.02, 0.0001]}`` gives every foot geom of the body
(``feet`` in its YAML) that contact dimension and (sliding, torsional, rolling) friction. The
generated scenes use condim 3 (no torsional friction): a 3D walker could spin on a planted
foot; walking from standing was first learnt with torsional friction. Set on the model
after compiling, it gives the same model as a scene file edited to those values.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

KEYS = {"condim", "friction"}


def apply_foot_contact(model: mujoco.MjModel, foot_geoms: Mapping[str, np.ndarray],
                       spec: Mapping[str, Any] | None) -> None:
    """Set ``spec``'s condim and friction on the foot geoms (per side, geom ids) in place."""
    if not spec:
        return
    unknown = set(spec) - KEYS
    if unknown:
        raise KeyError(f"env.foot_contact has unknown keys {sorted(unknown)}; use "
                       f"{sorted(KEYS)} (e.g. {{condim: 4, friction: [0.8, 0.02, 0.0001]}})")
    ids = np.concatenate([np.asarray(g, int) for g in foot_geoms.values()])
    if "condim" in spec:
        condim = int(spec["condim"])
        if condim not in (1, 3, 4, 6):
            raise ValueError(f"env.foot_contact.condim={spec['condim']}: one of 1, 3, 4, 6 "
                             "(MuJoCo: frictionless, sliding, + torsional, + rolling)")
        model.geom_condim[ids] = condim
    if "friction" in spec:
        friction = np.asarray(spec["friction"], float)
        if friction.shape != (3,) or (friction < 0).any() or not np.isfinite(friction).all():
            raise ValueError(f"env.foot_contact.friction={spec['friction']}: three "
                             "non-negative numbers (sliding, torsional, rolling)")
        model.geom_friction[ids] = friction
