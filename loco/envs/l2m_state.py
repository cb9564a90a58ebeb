"""The Learn-to-Move body state, vectorised over worlds (osim-rl ``L2M2019Env`` conventions).

97 values (paper 000 section 2.1; osim-rl ``get_observation`` without the target field):
pelvis height, pitch (+ forward), roll (+ to the right), 6 velocities in the pelvis heading
frame (forward, leftward, upward, pitch, roll, yaw rates); then per leg (right, left):
3 GRF normalised by body weight (forward, lateral - rightward for the right leg, leftward
for the left - and upward), hip abduction, hip extension, knee extension, ankle extension
(plantarflexion) angles and their rates, and 11 muscles in L2M order (HAB, HAD, HFL, GLU,
HAM, RF, VAS, BFSH, GAS, SOL, TA) x (force / F0, length / L0, velocity / L0).

The generated bodies keep OpenSim's coordinates in ``qpos`` (assets/models/README.md), so
the OpenSim quantities osim-rl reads map one to one: OpenSim ground x forward, y up, z right;
MuJoCo world x forward, y left, z up. Muscle quantities are MuJoCo's rigid-tendon normalised
fibre force, length and velocity (F0, L0 from the compiled actuator). Coordinates a body
lacks (the planar body's pelvis_tz, list, rotation, hip adduction) read 0.

Another body says in its YAML how it is read (`loco.envs.body`): ``root`` (a free joint,
converted by `loco.envs.free_root`, or a slide/hinge per role), ``height_joint``,
``leg_joints`` and ``signs`` (relative to the L2M2019 sense), ``muscle_groups`` (pooled by
`loco.envs.muscle_groups`), ``floor_geom`` with ``grf_sensors`` (checked by
`loco.envs.body_probe`) and ``effort_muscles`` (the ``activation`` the effort terms read is
scaled by sqrt(effort_muscles / n_muscles)). `L2MBody` refuses a body it cannot read with
one `BodySpecError` listing every problem, each naming the YAML key and the fix.
"""

from __future__ import annotations

import mujoco
import numpy as np

from loco.envs.body import BodySpec, BodySpecError
from loco.envs.body_keys import L2M_LEG, LEG_ROLES, ROOT_EXAMPLE, ROOT_ROLES, RootSpec
from loco.envs.body_probe import grf_sensor_problems, standing_problems
from loco.envs.free_root import FreeRoot
from loco.envs.muscle_groups import GroupTable, group_actuators, peak_forces, take

G = 9.80665
L2M_MUSCLES = ("abd", "add", "iliopsoas", "glut_max", "hamstrings", "rect_fem", "vasti",
               "bifemsh", "gastroc", "soleus", "tib_ant")
ROOT = ("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt", "pelvis_list", "pelvis_rotation")
LEG_JOINTS = ("hip_adduction", "hip_flexion", "knee_angle", "ankle_angle")
# osim-rl sign: hip_abd = -adduction, hip = -flexion, knee = +knee_angle, ankle = -ankle_angle
LEG_SIGNS = np.array([-1.0, -1.0, 1.0, -1.0])


def _qadr(model: mujoco.MjModel, name: str | None) -> tuple[int, int]:
    j = -1 if name is None else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    return (-1, -1) if j < 0 else (int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]))


def _sign_problems(m: mujoco.MjModel, names: list[str], signs: dict) -> list[str]:
    """The knee must read negative in flexion and the hip positive (L2M2019's ranges):
    judged from the middle of a limited joint's range (MyoLeg's knee: [0, 2.09])."""
    out = []
    for role, want in (("hip_flexion", 1.0), ("knee", -1.0)):
        name = names[LEG_ROLES.index(role)]
        j = -1 if name is None else mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0 or not m.jnt_limited[j]:
            continue
        lo, hi = (float(x) for x in m.jnt_range[j])
        s = signs.get(role, 1.0)
        if (lo + hi) / 2 * s * want < -0.1:
            body_sense = "positive" if (lo + hi) * want < 0 else "negative"
            l2m_sense = "negative" if want < 0 else "positive"
            fix = f"add signs: {{{role}: -1}}" if s > 0 else f"drop signs.{role} (-1 flips it)"
            out.append(f"signs.{role}: joint {name!r} has range [{lo:.2f}, {hi:.2f}], "
                       f"{body_sense} in flexion; the L2M state reads the {role} {l2m_sense} "
                       f"in flexion (L2M2019's sense): {fix}")
    return out


class L2MBody:
    """Index tables for one body; `compute(buf)` returns the batched L2M quantities."""

    def __init__(self, body: BodySpec) -> None:
        m = body.model
        self.body, self.model = body, m
        self.mass = float(m.body_subtreemass[0])
        self.weight = self.mass * G
        problems: list[str] = []
        signs = dict(getattr(body, "signs", {}) or {})
        self._root(body, getattr(body, "root", RootSpec()), signs, problems)
        legs = {}
        leg_names = getattr(body, "leg_joints", None)
        for side in ("r", "l"):
            names = (leg_names[side] if leg_names else [n.format(side) for n in L2M_LEG])
            js = [_qadr(m, n) for n in names]
            sign = LEG_SIGNS * np.array([signs.get(r, 1.0) for r in LEG_ROLES])
            legs[side] = (np.array([j[0] for j in js]), np.array([j[1] for j in js]), sign)
            if side == "r":  # (one sign serves both legs)
                problems += _sign_problems(m, names, signs)
        self.legs = legs
        # MuJoCo muscle normalisation: L0 = (lr1 - lr0) / (range1 - range0), LT = lr0 - r0 L0
        nu = m.nu
        lr, rng = m.actuator_lengthrange, m.actuator_gainprm[:, :2]
        self.f0 = peak_forces(m)
        self.l0 = np.ones(nu)
        self.lt = np.zeros(nu)
        for a in range(nu):
            if m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_MUSCLE:
                self.l0[a] = (lr[a, 1] - lr[a, 0]) / (rng[a, 1] - rng[a, 0])
                self.lt[a] = lr[a, 0] - rng[a, 0] * self.l0[a]
        groups, bad = group_actuators(body)
        problems += bad
        w = [[[max(self.f0[a], 1e-9) for a in g] for g in groups[s]] for s in ("r", "l")]
        self.tables = {s: GroupTable(groups[s], w[i]) for i, s in enumerate(("r", "l"))}
        act = [[int(m.actuator_actadr[a]) for a in g] for s in ("r", "l") for g in groups[s]]
        self.act_table = GroupTable(act, w[0] + w[1])
        static = grf_sensor_problems(body)
        problems += static
        self.grf_adr = {}
        for side in ("r", "l"):
            sid = body.grf_sensors.get(side)
            if sid is not None and not static:
                s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, sid)
                self.grf_adr[side] = int(m.sensor_adr[s])
        if not problems:
            problems += standing_problems(body, self.grf_adr, self.weight)
        if problems:
            head = f"body {body.name}: the L2M state (Stand, Walk) cannot read it"
            raise BodySpecError(f"{head}: {problems[0]}" if len(problems) == 1 else
                                head + ":\n" + "\n".join(f"  - {p}" for p in problems))
        self.muscle_act = np.array([m.actuator_actadr[a] for a in body.muscle_ids], int)
        self.n_muscles = len(body.muscle_ids)
        effort = getattr(body, "effort_muscles", None)
        self.effort_scale = (None if not effort or effort == self.n_muscles
                             else float(np.sqrt(effort / self.n_muscles)))

    def _root(self, body: BodySpec, root: RootSpec, signs: dict, problems: list[str]) -> None:
        """Sets how the base is read: `free` (a `FreeRoot`) or `root_q`/`root_v` (qpos/qvel
        columns per role, -1 reading 0), `root_sign` and the height column `height_q`."""
        m = body.model
        self.free, self.root_q, self.root_v, self.root_sign, self.height_q = (None,) * 5
        root_signs = {r: s for r, s in signs.items() if r in ROOT_ROLES}
        if root.free is not None:
            j = m.joint(root.free)
            self.free = FreeRoot(j.qposadr[0], j.dofadr[0], root.forward, root.up)
            if root_signs:
                problems.append(f"signs: {sorted(root_signs)} are for slide/hinge roots; a "
                                "free root is read from its quaternion, drop them")
            if getattr(body, "height_joint", None) is not None:
                problems.append("height_joint: a free root's height is its body's world z; "
                                "drop height_joint")
            return
        rj = [_qadr(m, root.joints.get(r)) for r in ROOT_ROLES]
        absent = [r for r, a in zip(ROOT_ROLES[:2], rj) if a[0] < 0]
        if absent:  # (only possible for the default: load_body checks explicit names)
            J = mujoco.mjtJoint
            free = [n for n in body.root_joints
                    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) >= 0
                    and m.joint(n).type[0] == J.mjJNT_FREE]
            what = (f"its root is the free joint {free[0]!r}, whose body's forward and up "
                    "axes the YAML must name" if free else
                    f"it has no slide joints {[ROOT[ROOT_ROLES.index(r)] for r in absent]} "
                    f"(its root joints: {list(body.root_joints)})")
            problems.append(f"root: {what}; add e.g. {ROOT_EXAMPLE}")
            return
        self.root_q = np.array([a[0] for a in rj])
        self.root_v = np.array([a[1] for a in rj])
        if root_signs:
            self.root_sign = np.array([root_signs.get(r, 1.0) for r in ROOT_ROLES])
        hj = getattr(body, "height_joint", None)
        if hj is not None and _qadr(m, hj)[0] != self.root_q[1]:
            self.height_q = _qadr(m, hj)[0]

    def root(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """OpenSim pelvis coordinates and rates [N, 6] (tx, ty = height, tz, tilt, list,
        rotation) from qpos [N, nq] and qvel [N, nv]."""
        if self.free is not None:
            return self.free.read(q, v)
        rq, rv = take(q, self.root_q), take(v, self.root_v)
        if self.root_sign is not None:
            rq, rv = rq * self.root_sign, rv * self.root_sign
        if self.height_q is not None:
            rq[:, 1] = q[:, self.height_q]
        return rq, rv

    def compute(self, buf: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Batched quantities from `BatchSim.buf` (see the module docs for conventions)."""
        q, v = buf["qpos"], buf["qvel"]
        rq, rv = self.root(q, v)
        n = len(q)
        yaw = rq[:, 5]
        c, s = np.cos(yaw), np.sin(yaw)
        vx, vz = rv[:, 0], rv[:, 2]  # OpenSim ground: x forward, y up, z right
        # osim-rl rotate_frame(x, y, yaw): x cos - y sin, x sin + y cos
        dx_local = c * vx - s * vz
        dy_local = s * vx + c * vz
        pelvis = np.stack([rq[:, 1], -rq[:, 3], rq[:, 4], dx_local, -dy_local, rv[:, 1],
                           -rv[:, 3], rv[:, 4], rv[:, 5]], 1)
        sd = buf["sensordata"]
        force = -buf["actuator_force"] / self.f0
        length = (buf["actuator_length"] - self.lt) / self.l0
        vel = buf["actuator_velocity"] / self.l0 if "actuator_velocity" in buf else 0.0 * force
        legs, grf_world, joints = {}, {}, {}
        for side in ("r", "l"):
            jq, jv, sign = self.legs[side]
            a = self.grf_adr[side]
            f = sd[:, a:a + 3] / self.weight  # MuJoCo world: x forward, y left, z up
            # osim-rl: rotate_frame(forward, rightward, yaw); left leg reports leftward
            gx = c * f[:, 0] - s * (-f[:, 1])
            gy = s * f[:, 0] + c * (-f[:, 1])
            grf = np.stack([gx, gy if side == "r" else -gy, f[:, 2]], 1)
            ang = take(q, jq) * sign
            rate = take(v, jv) * sign
            group = self.tables[side]
            m = np.stack([group(force), group(length), group(vel)], 2)
            legs[side] = np.concatenate([grf, ang, rate, m.reshape(n, -1)], 1)
            grf_world[side] = f
            joints[side] = (ang, rate)
        act = buf["act"][:, self.muscle_act] if len(self.muscle_act) else np.zeros((n, 0))
        if self.effort_scale is not None:
            act = act * self.effort_scale
        return {
            "pelvis": pelvis, "r_leg": legs["r"], "l_leg": legs["l"], "yaw": yaw,
            "root_q": rq, "root_v": rv, "grf_r": grf_world["r"], "grf_l": grf_world["l"],
            "joints_r": joints["r"], "joints_l": joints["l"], "activation": act,
            "act_l2m": self.act_table(buf["act"]),
        }


def start_height_problem(l2m: L2MBody, fall_height: float, key: str = "env.fall_height"
                         ) -> str | None:
    """A line when the body's initial state (keyframe, else qpos0) already reads as fallen:
    every episode would end after its first step."""
    m, body = l2m.model, l2m.body
    if body.keyframe is not None:
        k = m.key(body.keyframe).id
        qpos, qvel = m.key_qpos[k][None], m.key_qvel[k][None]
    else:
        qpos, qvel = m.qpos0[None], np.zeros((1, m.nv))
    h = float(l2m.root(qpos, qvel)[0][0, 1])
    if h >= fall_height:
        return None
    source = ("its free root body's z" if l2m.free is not None else
              f"joint {getattr(body, 'height_joint', None) or body.root.joints.get('up')!r}")
    return (f"body {body.name}: the pelvis height at the start ({source}, keyframe "
            f"{body.keyframe!r}) is {h:.3f} m, below {key}={fall_height}: every episode would "
            "end after one step; check root/height_joint in the body YAML and its keyframe, "
            f"or lower {key}")
