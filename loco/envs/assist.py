"""Training assist: springs and dampers on named joints, a virtual helper for learning.

``env.assist: {scale: s, stiffness: {joint: k}, damping: {joint: c}}`` adds s*k (N/m or
N m/rad, toward the joint's spring reference, 0 for the L2M root and hip joints) and s*c
(N s/m or N m s/rad) to the compiled model. On the pelvis's sideways and yaw joints and the
hip adductions it holds the 3D body nearly planar, so that a gait learnt on the planar twin
can walk in 3D while lateral balance is learnt; a list of runs that lowers ``scale`` to 0,
each starting from the last (``algo.pretrained``), removes it: the assistive-force
curriculum of Yu, Turk & Liu 2018 ("Learning symmetric and low-energy locomotion", ACM TOG
37(4)). Not in paper 000; results under an assist are not results of the unassisted body.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco

KEYS = {"scale", "stiffness", "damping"}


def apply_assist(model: mujoco.MjModel, assist: Mapping[str, Any] | None) -> None:
    """Add the assist's joint stiffness and damping to ``model`` in place (None: nothing)."""
    if not assist:
        return
    unknown = set(assist) - KEYS
    if unknown:
        raise KeyError(f"env.assist has unknown keys {sorted(unknown)}; use {sorted(KEYS)}")
    scale = float(assist.get("scale", 1.0))
    if scale < 0:
        raise ValueError(f"env.assist.scale={scale}: a factor >= 0 (0 turns the assist off)")
    for kind in ("stiffness", "damping"):
        for name, value in dict(assist.get(kind) or {}).items():
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, str(name))
            if j < 0:
                raise KeyError(f"env.assist.{kind}: the model has no joint {name!r}; name "
                               "one of its joints (e.g. pelvis_list, hip_adduction_r)")
            if float(value) < 0:
                raise ValueError(f"env.assist.{kind}.{name}={value}: must be >= 0")
            if kind == "stiffness":
                model.jnt_stiffness[j] += scale * float(value)
            else:
                model.dof_damping[model.jnt_dofadr[j]] += scale * float(value)
