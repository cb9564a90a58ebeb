"""The optional body-YAML keys that say how the L2M tasks read a body (see `loco.envs.body`).

``root``, ``leg_joints``, ``signs``, ``muscle_groups``, ``floor_geom`` and ``effort_muscles``
are parsed here and their names checked against the compiled model; every problem is one
line naming the key and an example to write instead. Each key's default is what the tasks
read from the generated L2M2019 bodies (assets/models/bodies/*.yaml), so those YAMLs,
which give none of them, read as before. What the keys *mean* to the L2M state (which
values, frames, signs) is in `loco.envs.l2m_state`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco

# The 11 L2M2019 muscles per leg, in the observation's order, and the actuator names the
# generated bodies give them (osim-rl's gait14dof22musc; `loco.envs.l2m_state`).
L2M_GROUPS = ("HAB", "HAD", "HFL", "GLU", "HAM", "RF", "VAS", "BFSH", "GAS", "SOL", "TA")
L2M_MUSCLE_NAMES = ("abd", "add", "iliopsoas", "glut_max", "hamstrings", "rect_fem", "vasti",
                    "bifemsh", "gastroc", "soleus", "tib_ant")
SIDES = ("r", "l")
# root roles, each read as OpenSim's pelvis coordinate of the same place in the L2M state
ROOT_ROLES = ("forward", "up", "lateral", "pitch", "roll", "yaw")
L2M_ROOT = dict(zip(ROOT_ROLES, ("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt",
                                 "pelvis_list", "pelvis_rotation")))
LEG_ROLES = ("hip_adduction", "hip_flexion", "knee", "ankle")
L2M_LEG = ("hip_adduction_{}", "hip_flexion_{}", "knee_angle_{}", "ankle_angle_{}")
AXES = ("x", "-x", "y", "-y", "z", "-z")
KEYS = ("root", "leg_joints", "signs", "muscle_groups", "floor_geom", "effort_muscles")

ROOT_EXAMPLE = ("root: {free: root, forward: -y, up: z} (a free joint and its body's local "
                "forward and up axes) or root: {forward: pelvis_tx, up: pelvis_ty, lateral: "
                "pelvis_tz, pitch: pelvis_tilt, roll: pelvis_list, yaw: pelvis_rotation}")
GROUPS_EXAMPLE = ("muscle_groups: {r: {HAB: [glmed1_r, glmed2_r], HAD: [addlong_r], ...}, "
                  "l: {...}} (groups " + ", ".join(L2M_GROUPS) + ")")


@dataclass(frozen=True)
class RootSpec:
    """How the base is read: a free joint and its body's local axes, or one joint per role.

    ``explicit`` is False for the default (the YAML has no ``root``): roles read from the
    joints named as in L2M2019, those beyond ``forward`` and ``up`` reading 0 when absent.
    """

    free: str | None = None
    forward: str = "x"
    up: str = "z"
    joints: dict[str, str] = field(default_factory=lambda: dict(L2M_ROOT))
    explicit: bool = False


@dataclass(frozen=True)
class ReadKeys:
    """The parsed optional keys (defaults: the generated L2M2019 bodies' reading)."""

    root: RootSpec = field(default_factory=RootSpec)
    leg_joints: dict[str, list[str]] | None = None  # side -> 4 joints in LEG_ROLES order
    signs: dict[str, float] = field(default_factory=dict)  # role -> +-1 (absent: +1)
    muscle_groups: dict[str, dict[str, list[str]]] | None = None  # side -> group -> names
    floor_geom: str = "floor"
    effort_muscles: float | None = None


def _exists(model: mujoco.MjModel, objtype: mujoco.mjtObj, name: str) -> bool:
    return mujoco.mj_name2id(model, objtype, str(name)) >= 0


def _jtype(model: mujoco.MjModel, name: str) -> int:
    return int(model.jnt_type[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)])


def parse_root(raw: Mapping[str, Any], model: mujoco.MjModel, bad: Callable[[str], None]
               ) -> RootSpec:
    """``root``: ``{free, forward, up}`` or a joint per role in ROOT_ROLES (module docs)."""
    spec = raw.get("root")
    if spec is None:
        return RootSpec()
    if not isinstance(spec, Mapping):
        bad(f"root: a mapping, not {spec!r}; e.g. {ROOT_EXAMPLE}")
        return RootSpec()
    roots = [str(j) for j in raw.get("root_joints", [])]
    J = mujoco.mjtJoint
    if "free" in spec:
        extra = sorted(set(spec) - {"free", "forward", "up"})
        if extra:
            bad(f"root: a free root takes free, forward, up, not {extra}; e.g. "
                "root: {free: root, forward: x, up: z}")
        name, fwd, up = str(spec["free"]), str(spec.get("forward", "x")), str(spec.get("up", "z"))
        for k, axis in (("forward", fwd), ("up", up)):
            if axis not in AXES:
                bad(f"root.{k}: {axis!r} is not an axis of the root body's frame; one of {AXES}")
        if fwd in AXES and up in AXES and fwd.strip("-") == up.strip("-"):
            bad(f"root: forward {fwd!r} and up {up!r} must be different axes, e.g. "
                "forward: x, up: z")
        if not _exists(model, mujoco.mjtObj.mjOBJ_JOINT, name):
            bad(f"root.free: joint {name!r} is not in the MJCF; name its free joint, e.g. "
                "<freejoint name=\"root\"/> and root: {free: root}")
        elif _jtype(model, name) != J.mjJNT_FREE:
            bad(f"root.free: joint {name!r} is not a free joint; for slide and hinge roots "
                f"give a joint per role: {ROOT_EXAMPLE.split(' or ')[1]}")
        if name not in roots:
            bad(f"root.free: {name!r} is not listed under root_joints; e.g. root_joints: [{name}]")
        return RootSpec(free=name, forward=fwd, up=up, explicit=True)
    unknown = sorted(set(spec) - set(ROOT_ROLES))
    if unknown:
        bad(f"root: unknown roles {unknown}; use free (a free joint) or {list(ROOT_ROLES)}")
    for role in ("forward", "up"):
        if role not in spec:
            bad(f"root.{role}: missing; a slide/hinge root needs at least forward and up "
                f"slides, e.g. root: {{forward: pelvis_tx, up: pelvis_ty}}")
    joints = {r: str(spec[r]) for r in ROOT_ROLES if r in spec}
    for role, name in joints.items():
        want = J.mjJNT_SLIDE if role in ("forward", "up", "lateral") else J.mjJNT_HINGE
        kind = "slide" if want == J.mjJNT_SLIDE else "hinge"
        if not _exists(model, mujoco.mjtObj.mjOBJ_JOINT, name):
            bad(f"root.{role}: joint {name!r} is not in the MJCF; name a {kind} joint of the "
                f"base, e.g. root: {{{role}: {L2M_ROOT[role]}}}")
        elif _jtype(model, name) != want:
            bad(f"root.{role}: joint {name!r} is not a {kind}; {role} is a "
                f"{'translation' if kind == 'slide' else 'rotation'} of the base")
        if name not in roots:
            bad(f"root.{role}: {name!r} is not listed under root_joints; add it there")
    return RootSpec(joints=joints, explicit=True)


def parse_leg_joints(raw: Mapping[str, Any], model: mujoco.MjModel,
                     bad: Callable[[str], None]) -> dict[str, list[str]] | None:
    """``leg_joints``: per side the hip adduction, hip flexion, knee and ankle joints."""
    spec = raw.get("leg_joints")
    if spec is None:
        return None
    example = ("leg_joints: {r: [hip_adduction_r, hip_flexion_r, knee_angle_r, ankle_angle_r], "
               "l: [...]}")
    if not isinstance(spec, Mapping) or set(spec) != set(SIDES):
        bad(f"leg_joints: one list per side r and l; e.g. {example}")
        return None
    out = {}
    for side in SIDES:
        names = [str(n) for n in spec[side]]
        if len(names) != len(LEG_ROLES):
            bad(f"leg_joints.{side}: {len(names)} joints; give 4 in the order {list(LEG_ROLES)}, "
                f"e.g. {example}")
            continue
        for role, n in zip(LEG_ROLES, names):
            if not _exists(model, mujoco.mjtObj.mjOBJ_JOINT, n):
                bad(f"leg_joints.{side}: the {role} joint {n!r} is not in the MJCF")
        out[side] = names
    return out


def parse_signs(raw: Mapping[str, Any], bad: Callable[[str], None]) -> dict[str, float]:
    """``signs``: per leg or root role, +1 or -1 relative to the L2M2019 convention."""
    spec = raw.get("signs")
    if spec is None:
        return {}
    if not isinstance(spec, Mapping):
        bad("signs: a mapping of role to +1 or -1, e.g. signs: {knee: -1}")
        return {}
    out = {}
    for role, s in spec.items():
        if role not in LEG_ROLES + ROOT_ROLES:
            bad(f"signs: unknown role {role!r}; choose from {list(LEG_ROLES + ROOT_ROLES)}, "
                "e.g. signs: {knee: -1}")
        elif s not in (1, -1):
            bad(f"signs.{role}: {s!r}; +1 (the L2M2019 sense) or -1 (the opposite)")
        else:
            out[str(role)] = float(s)
    return out


def parse_muscle_groups(raw: Mapping[str, Any], model: mujoco.MjModel, muscles: list[str],
                        bad: Callable[[str], None]) -> dict[str, dict[str, list[str]]] | None:
    """``muscle_groups``: per side, L2M group -> the body's muscles in it (each in one group)."""
    spec = raw.get("muscle_groups")
    if spec is None:
        return None
    if not isinstance(spec, Mapping) or set(spec) != set(SIDES):
        bad(f"muscle_groups: one mapping per side r and l; e.g. {GROUPS_EXAMPLE}")
        return None
    out: dict[str, dict[str, list[str]]] = {}
    seen: dict[str, str] = {}
    for side in SIDES:
        groups = spec[side] or {}
        unknown = sorted(set(groups) - set(L2M_GROUPS))
        if unknown:
            bad(f"muscle_groups.{side}: unknown groups {unknown}; the L2M groups are "
                f"{list(L2M_GROUPS)}")
        out[side] = {}
        for g in L2M_GROUPS:
            names = [str(n) for n in (groups.get(g) or [])]
            for n in names:
                if n not in muscles:
                    bad(f"muscle_groups.{side}.{g}: {n!r} is not under muscles; list it there "
                        "or fix the name")
                elif n in seen:
                    bad(f"muscle_groups.{side}.{g}: {n!r} is already in {seen[n]}; a muscle "
                        "belongs to one group")
                seen.setdefault(n, f"{side}.{g}")
            out[side][g] = names
    unmapped = [n for n in muscles if n not in seen]
    if unmapped:
        bad(f"muscle_groups: muscles {unmapped} are in no group, so no observation would see "
            f"them; add each to the group of its main action, e.g. {GROUPS_EXAMPLE}")
    return out


def parse_read_keys(raw: Mapping[str, Any], model: mujoco.MjModel, problems: list[str]
                    ) -> ReadKeys:
    """All the optional keys of `KEYS`; appends a line per problem to ``problems``."""
    def bad(msg: str) -> None:
        problems.append(f"  - {msg}")

    floor = raw.get("floor_geom")
    if floor is not None and not _exists(model, mujoco.mjtObj.mjOBJ_GEOM, floor):
        bad(f"floor_geom: geom {floor!r} is not in the MJCF; name the geom the feet stand on, "
            "e.g. <geom name=\"floor\" type=\"plane\" .../> and floor_geom: floor")
    effort = raw.get("effort_muscles")
    if effort is not None and (not isinstance(effort, int | float) or effort <= 0):
        bad(f"effort_muscles: {effort!r}; the muscle count the effort weights were tuned for, "
            "e.g. effort_muscles: 22")
        effort = None
    return ReadKeys(
        root=parse_root(raw, model, bad),
        leg_joints=parse_leg_joints(raw, model, bad),
        signs=parse_signs(raw, bad),
        muscle_groups=parse_muscle_groups(raw, model, [str(m) for m in raw.get("muscles", [])],
                                          bad),
        floor_geom=str(floor) if floor is not None else "floor",
        effort_muscles=None if effort is None else float(effort),
    )
