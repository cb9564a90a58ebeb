"""Bring-your-own body: any MJCF plus a small YAML that names its parts.

Tasks never hard-code joint or muscle names; they read them from a :class:`BodySpec`.
A walk-through from a foreign model (MyoSuite's MyoLeg) to a Stand and a Walk run, with
the mistakes and the error each gives: docs/bring_your_own_body.md. The YAML (see
``assets/models/bodies/*.yaml``) names:

- ``name``; ``mjcf``: per terrain (``flat``, ``uneven``) the scene file, relative to
  assets/models/ or absolute (``env.mjcf`` overrides it);
- ``root_joints``: the free-floating base's joints (a free joint, or slides and hinges);
- ``joints``: the body's articulated joints (initial-state noise, reference starts, logs);
- ``muscles``: actuator names driven in [0, 1]; ``motors``: other actuators in [-1, 1];
- ``feet``: per side, the contact geoms of that foot;
- ``grf_sensors``: per side, a 3-D ``contact`` sensor (net force on the foot, world frame,
  positive up), e.g. ``<contact name="grf_r" geom1="floor" subtree2="calcn_r" data="force"
  reduce="netforce"/>``; the L2M tasks need them (`foot_grf` sums contacts without);
- ``imu``: ``site`` plus ``accelerometer``, ``gyro``, ``framequat`` sensor names (the Walk
  task reads the pelvis orientation from ``framequat``, default ``imu_quat``);
- ``keyframe`` (optional): the initial-state keyframe, e.g. ``standing``;
- ``provenance`` (optional, not read): where the model comes from, its version and licence.

How the L2M tasks (Stand, Walk; `loco.envs.l2m_state`) read the body; all optional, each
default being what the generated L2M2019 bodies need, so their YAMLs give none
(parsed by `loco.envs.body_keys`):

- ``root``: the base. A free joint with its body's local forward and up axes (the
  position comes from qpos, the orientation from the quaternion as OpenSim's pelvis tilt,
  list, rotation, the rates from qvel)::

      root: {free: root, forward: -y, up: z}

  or a slide/hinge joint per role, each read as the OpenSim pelvis coordinate of that role
  (forward = pelvis_tx, up = pelvis_ty, lateral = pelvis_tz + to the right, pitch =
  pelvis_tilt + nose up, roll = pelvis_list + right side down, yaw = pelvis_rotation + to
  the left); a planar body gives forward, up and pitch only, the rest read 0::

      root: {forward: pelvis_tx, up: pelvis_ty, pitch: pelvis_tilt}

  Default: the L2M2019 names ``pelvis_tx`` ... ``pelvis_rotation``; a free joint
  without ``root`` is refused (its body's axes cannot be guessed).
- ``height_joint``: the slide whose value is the pelvis height the tasks compare with
  ``env.fall_height`` (default: the ``up`` root joint; a free root: its body's world z)::

      height_joint: pelvis_ty

- ``floor_geom``: the geom the feet stand on, the one the GRF sensors' ``geom1`` names
  (default ``floor``); the tasks refuse a body whose feet stand on another geom at its
  keyframe, or whose GRF sensors read nothing there::

      floor_geom: floor

- ``leg_joints``: per side, the hip adduction, hip flexion, knee and ankle joints the L2M
  state observes, in that order (default ``hip_adduction_r, hip_flexion_r, knee_angle_r,
  ankle_angle_r`` and ``_l``; absent defaults read 0)::

      leg_joints: {r: [hip_adduction_r, hip_flexion_r, knee_angle_r, ankle_angle_r],
                   l: [hip_adduction_l, hip_flexion_l, knee_angle_l, ankle_angle_l]}

- ``signs``: +1 or -1 per leg role (``hip_adduction``, ``hip_flexion``, ``knee``,
  ``ankle``) or root role, relative to the L2M2019 model's sense (adduction +, flexion +,
  knee negative in flexion, ankle dorsiflexion +); a body whose knee range is positive in
  flexion (MyoLeg's) needs::

      signs: {knee: -1}

- ``muscle_groups``: per side, the body's muscles in each of the 11 L2M groups (HAB, HAD,
  HFL, GLU, HAM, RF, VAS, BFSH, GAS, SOL, TA); every muscle in exactly one group. A group
  reads the F0-weighted mean of its muscles' normalised force, length, velocity and
  activation, i.e. the group's total force over its total peak force, as one L2M muscle of
  peak force sum(F0) would. Default: each group is the actuator of its L2M2019 name
  (``abd_r`` ... ``tib_ant_l``; absent ones read 0), and a muscle of another name is
  refused (it would not be observed)::

      muscle_groups:
        r: {HAB: [glmed1_r, glmed2_r], HAD: [addlong_r], ..., TA: [tibant_r]}
        l: {HAB: [glmed1_l, glmed2_l], HAD: [addlong_l], ..., TA: [tibant_l]}

- ``effort_muscles``: the muscle count the effort weights were tuned for. The effort terms
  (Walk's ``effort_cost``: sum of activation^2; Stand's ``stand_effort``: its norm) then
  read each activation scaled by sqrt(effort_muscles / n_muscles): the sum scales by
  effort_muscles / n_muscles, so a body whose muscles all work at a level pays what the
  22-muscle body pays at that level and the reward weights keep their meaning. Default:
  no scaling::

      effort_muscles: 22

The parts the Walk task tracks (pelvis, feet bodies and a ``head`` site) are the env
config's ``env.parts``, not the YAML's. :func:`load_body` compiles the MJCF, checks every
name and raises :class:`BodySpecError` listing *all* missing names and how to fix them;
``python -m loco.assets_build check <yaml>`` builds and steps each task on the body.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field, fields
from pathlib import Path

import mujoco
import numpy as np
import yaml

from loco.envs.body_keys import KEYS, RootSpec, parse_read_keys

BASE_KEYS = ("name", "mjcf", "root_joints", "joints", "muscles", "motors", "feet",
             "grf_sensors", "imu", "keyframe", "height_joint", "provenance")
IMU_TYPES = {"accelerometer": mujoco.mjtSensor.mjSENS_ACCELEROMETER,
             "gyro": mujoco.mjtSensor.mjSENS_GYRO, "framequat": mujoco.mjtSensor.mjSENS_FRAMEQUAT}


class BodySpecError(ValueError):
    """The MJCF lacks something the body YAML names, or a task cannot read the body."""


@dataclass
class BodySpec:
    """Names from the YAML plus the indices they resolve to in the compiled model."""

    name: str
    mjcf_path: Path
    root_joints: list[str]
    joints: list[str]
    muscles: list[str]
    motors: list[str]
    feet: dict[str, list[str]]
    imu: dict[str, str]
    grf_sensors: dict[str, str] = field(default_factory=dict)
    keyframe: str | None = None
    height_joint: str | None = None
    # how the L2M tasks read it (module docs; defaults: the L2M2019 bodies' reading)
    root: RootSpec = field(default_factory=RootSpec)
    leg_joints: dict[str, list[str]] | None = None
    signs: dict[str, float] = field(default_factory=dict)
    muscle_groups: dict[str, dict[str, list[str]]] | None = None
    floor_geom: str = "floor"
    effort_muscles: float | None = None
    model: mujoco.MjModel | None = field(default=None, repr=False)
    # resolved indices
    joint_qpos: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)
    joint_dof: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)
    muscle_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)
    motor_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)
    foot_geoms: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    imu_site: int = -1

    @property
    def n_actions(self) -> int:
        return len(self.muscles) + len(self.motors)

    def sensor(self, data: mujoco.MjData, name: str) -> np.ndarray:
        """Reading of the named sensor (a view into ``data.sensordata``)."""
        return data.sensor(name).data


def _lookup(model: mujoco.MjModel, objtype: mujoco.mjtObj, name: str) -> int:
    return mujoco.mj_name2id(model, objtype, name)


def read_body_yaml(path: str | Path) -> dict:
    """A body YAML as a mapping; a file that is not one fails naming the file and the line."""
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as e:
        where = getattr(e, "problem_mark", None)
        at = f" at line {where.line + 1}" if where is not None else ""
        raise BodySpecError(f"{path}: not valid YAML{at} ({getattr(e, 'problem', e)}); see "
                            "the module docs of loco.envs.body for the format") from None
    if not isinstance(raw, dict):
        raise BodySpecError(f"{path}: a body YAML is a mapping of keys (name, root_joints, "
                            f"joints, muscles, feet, imu, mjcf), not {type(raw).__name__}")
    return raw


def load_body(mjcf_path: str | Path, spec_yaml: str | Path | dict) -> BodySpec:
    """Compile ``mjcf_path`` and resolve the names in ``spec_yaml`` (a path or a dict).

    Raises :class:`BodySpecError` naming every joint, actuator, geom, site, sensor or
    keyframe that the YAML lists but the model lacks, with what to do about each.
    """
    mjcf_path = Path(mjcf_path)
    if isinstance(spec_yaml, dict):
        raw, src = spec_yaml, f"{spec_yaml.get('name', '<unnamed>')!r} (a dict)"
    else:
        src = str(spec_yaml)
        raw = read_body_yaml(spec_yaml)
    try:
        model = mujoco.MjModel.from_xml_path(str(mjcf_path))
    except ValueError as e:
        raise BodySpecError(f"MuJoCo could not compile {mjcf_path}: {e}") from e
    required = ("name", "root_joints", "joints", "muscles", "feet", "imu")
    absent = [k for k in required if k not in raw]
    if absent:
        raise BodySpecError(f"{src}: missing top-level keys {absent}; see the module docs "
                            "of loco.envs.body for the YAML format")
    problems: list[str] = []
    obj = mujoco.mjtObj
    for k in raw:
        if k not in BASE_KEYS + KEYS:
            close = difflib.get_close_matches(str(k), BASE_KEYS + KEYS, 1)
            hint = f"did you mean {close[0]!r}?" if close else "see loco.envs.body's docs"
            problems.append(f"  - unknown key {k!r}: {hint}")

    def need(key: str, kind: str, objtype, names: list[str], fix: str) -> list[int]:
        ids = []
        for n in names:
            i = _lookup(model, objtype, n)
            if i < 0:
                problems.append(f"  - {key}: {kind} '{n}' not found: {fix}")
            ids.append(i)
        return ids

    jfix = "add it to the MJCF or remove/rename it in the YAML"
    need("root_joints", "joint", obj.mjOBJ_JOINT, list(raw["root_joints"]), jfix)
    joints = need("joints", "joint", obj.mjOBJ_JOINT, list(raw["joints"]), jfix)
    afix = "add an <actuator> of that name or fix the name"
    muscles = need("muscles", "actuator", obj.mjOBJ_ACTUATOR, list(raw["muscles"]), afix)
    motors = need("motors", "actuator", obj.mjOBJ_ACTUATOR, list(raw.get("motors", [])), afix)
    feet = {
        side: np.array(need(f"feet.{side}", "geom", obj.mjOBJ_GEOM, list(gs),
                            "name the foot's contact geoms in the MJCF (geom name=...)"), int)
        for side, gs in raw["feet"].items()
    }
    imu = dict(raw["imu"])
    site = str(imu.get("site", "imu"))
    imu_site = need("imu.site", "site", obj.mjOBJ_SITE, [site],
                    f"add a <site name=\"{site}\"/> on the base body or fix imu.site")[0]
    for k, want in IMU_TYPES.items():
        if k not in imu:
            continue
        where = f'objtype="site" objname="{site}"' if k == "framequat" else f'site="{site}"'
        s = need(f"imu.{k}", "sensor", obj.mjOBJ_SENSOR, [imu[k]],
                 f"add <{k} name=\"{imu[k]}\" {where}/> to the MJCF's <sensor> block")[0]
        if s >= 0 and model.sensor_type[s] != want:
            problems.append(f"  - imu.{k}: sensor '{imu[k]}' is not a <{k}> sensor")
    grf = dict(raw.get("grf_sensors", {}))
    for side, n in grf.items():
        need(f"grf_sensors.{side}", "sensor", obj.mjOBJ_SENSOR, [n],
             f"add <contact name=\"{n}\" geom1=\"floor\" subtree2=\"<foot body>\" "
             "data=\"force\" reduce=\"netforce\"/> to the MJCF's <sensor> block")
    key = raw.get("keyframe")
    if key is not None:
        need("keyframe", "keyframe", obj.mjOBJ_KEY, [key],
             "add a <keyframe><key name=...> or drop 'keyframe'")
    hj = raw.get("height_joint")
    if hj is not None:
        h = need("height_joint", "joint", obj.mjOBJ_JOINT, [hj], jfix)[0]
        if h >= 0 and model.jnt_type[h] != mujoco.mjtJoint.mjJNT_SLIDE:
            problems.append(f"  - height_joint: '{hj}' is not a slide joint; name the slide "
                            "whose value is the pelvis height, or drop the key for a free root")
    for a, n in zip(muscles, raw["muscles"]):
        if a >= 0 and model.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_MUSCLE:
            problems.append(f"  - muscles: actuator '{n}' is not a <muscle>: move it to "
                            "'motors'")
    keys = parse_read_keys(raw, model, problems)
    if problems:
        raise BodySpecError(f"body spec {src} does not match {mjcf_path}:\n" + "\n".join(problems))
    return BodySpec(
        name=raw["name"],
        mjcf_path=mjcf_path,
        root_joints=list(raw["root_joints"]),
        joints=list(raw["joints"]),
        muscles=list(raw["muscles"]),
        motors=list(raw.get("motors", [])),
        feet={k: list(v) for k, v in raw["feet"].items()},
        imu=imu,
        grf_sensors=grf,
        keyframe=key,
        height_joint=hj,
        **{f.name: getattr(keys, f.name) for f in fields(keys)},
        model=model,
        joint_qpos=np.array([model.jnt_qposadr[j] for j in joints], int),
        joint_dof=np.array([model.jnt_dofadr[j] for j in joints], int),
        muscle_ids=np.array(muscles, int),
        motor_ids=np.array(motors, int),
        foot_geoms=feet,
        imu_site=imu_site,
    )


def foot_grf(spec: BodySpec, data: mujoco.MjData, side: str) -> np.ndarray:
    """World-frame net contact force on one foot (N, positive up).

    Uses the YAML's ``grf_sensors`` entry when there is one; otherwise sums
    ``mj_contactForce`` over all contacts that involve one of the foot's geoms.
    """
    if side in spec.grf_sensors:
        return np.array(data.sensor(spec.grf_sensors[side]).data[:3])
    model = spec.model
    geoms = set(spec.foot_geoms[side].tolist())
    total = np.zeros(3)
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if c.geom1 in geoms or c.geom2 in geoms:
            mujoco.mj_contactForce(model, data, i, f6)
            f_world = c.frame.reshape(3, 3).T @ f6[:3]  # force of geom1 on geom2
            total += f_world if c.geom2 in geoms else -f_world
    return total


def scale_muscle_strength(model: mujoco.MjModel, factor: float) -> None:
    """Multiply every ``<muscle>``'s peak force by ``factor`` in place (e.g. paper 002's 1.5)."""
    for a in range(model.nu):
        if model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_MUSCLE:
            model.actuator_gainprm[a, 2] *= factor
            model.actuator_biasprm[a, 2] *= factor
