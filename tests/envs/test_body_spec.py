"""Bring your own body: the optional body-YAML keys, the free-joint root, and each mistake
of docs/bring_your_own_body.md giving one BodySpecError that names the YAML key.

The body here is a small hand-written free-joint biped (`write_body`): a pelvis with a free
joint, a torso with a head site, two legs with L2M-named joints and 5 muscles each.
"""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
import yaml

from loco.assets_build.check import check_body, task_problems
from loco.envs.body import BodySpecError, load_body
from loco.envs.free_root import FreeRoot, neutral_orientation
from loco.envs.gym_task import load_env_config
from loco.envs.l2m_state import L2MBody
from loco.envs.mujoco_batch import build_task, make_loco_env
from loco.paths import assets_dir

LEG = """
      <body name="femur_{s}" pos="0 {y} -0.05">
        <joint name="hip_flexion_{s}" axis="0 -1 0" range="-0.5 2.0"/>
        <joint name="hip_adduction_{s}" axis="{ax} 0 0" range="-0.5 0.5"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.42" size="0.05" mass="8"/>
        <body name="tibia_{s}" pos="0 0 -0.42">
          <joint name="knee_angle_{s}" axis="0 -1 0" range="{knee}"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.40" size="0.04" mass="4"/>
          <body name="calcn_{s}" pos="0 0 -0.40">
            <joint name="ankle_angle_{s}" axis="0 -1 0" range="-0.7 0.5"/>
            <geom name="heel_{s}" class="foot" pos="-0.03 0 -0.03"/>
            <body name="toes_{s}" pos="0.15 0 -0.03"><geom name="toe_{s}" class="foot"/></body>
          </body>
        </body>
      </body>"""
# (name, joint, gear, joint range): joint-transmission muscles, one per L2M group used
MUSCLES = (("hfl", "hip_flexion", -0.05, (-0.5, 2.0)), ("glu", "hip_flexion", 0.05, (-0.5, 2.0)),
           ("vas", "knee_angle", -0.04, None), ("sol", "ankle_angle", 0.05, (-0.7, 0.5)),
           ("ta", "ankle_angle", -0.04, (-0.7, 0.5)))
GROUPS = {"HFL": ["hfl"], "GLU": ["glu"], "VAS": ["vas"], "SOL": ["sol"], "TA": ["ta"]}
GRF = ('<contact name="grf_{s}" geom1="floor" subtree2="calcn_{s}" data="force" '
       'reduce="netforce"/>')
IMU_QUAT = '<framequat name="imu_quat" objtype="site" objname="imu"/>'


def scene(knee: str = "-2.4 0", height: float = 0.93, ground: str | None = None,
          grf: str = GRF, quat: str = IMU_QUAT, head: str = '<site name="head" pos="0 0 0.7"/>'
          ) -> str:
    """The biped's MJCF; ``ground`` replaces the floor geom's line."""
    lo, hi = (float(x) for x in knee.split())
    legs = "".join(LEG.format(s=s, y=y, ax=ax, knee=knee)
                   for s, y, ax in (("r", -0.1, 1), ("l", 0.1, -1)))
    mus = ""
    for s in "rl":
        for n, j, g, rng in MUSCLES:
            a, b = (g * x for x in (rng or (lo, hi)))
            mus += (f'    <muscle name="{n}_{s}" joint="{j}_{s}" gear="{g}" force="800" '
                    f'lengthrange="{min(a, b)} {max(a, b)}"/>\n')
    floor = ground or ('<geom name="floor" type="plane" size="10 10 0.1" contype="0" '
                       'conaffinity="1"/>')
    return f"""<mujoco model="freebiped">
  <option timestep="0.005"/>
  <compiler angle="radian"><lengthrange useexisting="true"/></compiler>
  <default><joint damping="2" armature="0.01"/><geom contype="1" conaffinity="0"/>
    <default class="foot"><geom type="sphere" size="0.03"/></default></default>
  <worldbody>
    {floor}
    <body name="pelvis" pos="0 0 {height}">
      <freejoint name="root"/>
      <geom type="box" size="0.08 0.12 0.06" mass="10"/>
      <site name="imu"/>
      <body name="torso" pos="0 0 0.1">
        <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.1" mass="30"/>{head}</body>{legs}
    </body>
  </worldbody>
  <actuator>
{mus}  </actuator>
  <sensor>
    <accelerometer name="imu_acc" site="imu"/><gyro name="imu_gyro" site="imu"/>{quat}
    {grf.format(s="r")}
    {grf.format(s="l")}
  </sensor>
  <keyframe><key name="standing" qpos="0 0 {height} 1 0 0 0 0 0 0 0 0 0 0 0"/></keyframe>
</mujoco>"""


def spec(**over) -> dict:
    """The biped's body YAML as a dict; ``over`` replaces (or with None drops) keys."""
    legs = {s: [f"hip_adduction_{s}", f"hip_flexion_{s}", f"knee_angle_{s}",
                f"ankle_angle_{s}"] for s in "rl"}
    raw = {
        "name": "freebiped", "root_joints": ["root"],
        "root": {"free": "root", "forward": "x", "up": "z"},
        "joints": legs["r"] + legs["l"],
        "muscles": [f"{n}_{s}" for s in "rl" for n, *_ in MUSCLES],
        "motors": [], "feet": {s: [f"heel_{s}", f"toe_{s}"] for s in "rl"},
        "grf_sensors": {"r": "grf_r", "l": "grf_l"},
        "imu": {"site": "imu", "accelerometer": "imu_acc", "gyro": "imu_gyro",
                "framequat": "imu_quat"},
        "keyframe": "standing", "floor_geom": "floor",
        "muscle_groups": {s: {g: [f"{n}_{s}" for n in ns] for g, ns in GROUPS.items()}
                          for s in "rl"},
        "effort_muscles": 22,
    }
    for k, v in over.items():
        if v is None:
            raw.pop(k, None)
        else:
            raw[k] = v
    return raw


def write_body(tmp_path: Path, raw: dict | None = None, **xml) -> Path:
    """Scene and YAML in ``tmp_path``; the YAML's path (for env.body)."""
    (tmp_path / "biped.xml").write_text(scene(**xml))
    raw = copy.deepcopy(raw or spec())
    raw["mjcf"] = {"flat": str(tmp_path / "biped.xml")}
    path = tmp_path / "biped.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def l2m_of(tmp_path: Path, raw: dict | None = None, **xml) -> L2MBody:
    path = write_body(tmp_path, raw, **xml)
    return L2MBody(load_body(tmp_path / "biped.xml", yaml.safe_load(path.read_text())))


# ---- the free root ----------------------------------------------------------------------------
def _poses(n: int, seed: int = 0):
    """Random OpenSim pelvis coordinates and rates, and the free-joint (qpos, qvel) of the
    generated 3D body's pelvis in each (MuJoCo's own kinematics and mj_differentiatePos)."""
    m = mujoco.MjModel.from_xml_path(str(assets_dir() / "models/gait14dof22musc.xml"))
    d = mujoco.MjData(m)
    free = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>")
    names = ("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt", "pelvis_list",
             "pelvis_rotation")
    qa = [m.joint(j).qposadr[0] for j in names]
    pel, rng, h = m.body("pelvis").id, np.random.default_rng(seed), 1e-7
    coords, rates, qpos, qvel = [], [], [], []
    for _ in range(n):
        c = rng.uniform(-1, 1, 6) * [2, 1, 2, 1.2, 0.6, 3.0]
        r = rng.normal(size=6)
        d.qpos[:], d.qvel[:] = 0.0, 0.0
        d.qpos[qa], d.qvel[qa] = c, r  # (the root's qpos and dof addresses coincide)
        mujoco.mj_kinematics(m, d)
        a = np.concatenate([d.xpos[pel], d.xquat[pel]])
        q1 = d.qpos.copy()
        mujoco.mj_integratePos(m, q1, d.qvel, h)
        d.qpos[:] = q1
        mujoco.mj_kinematics(m, d)
        b = np.concatenate([d.xpos[pel], d.xquat[pel]])
        v = np.zeros(6)
        mujoco.mj_differentiatePos(free, v, h, a, b)
        coords.append(c), rates.append(r), qpos.append(a), qvel.append(v)
    return np.array(coords), np.array(rates), np.array(qpos), np.array(qvel)


def test_a_free_root_reads_as_opensims_pelvis_coordinates_and_rates():
    coords, rates, qpos, qvel = _poses(64)
    # the generated body's pelvis frame is OpenSim's: forward its local x, up its local y
    got_q, got_v = FreeRoot(0, 0, forward="x", up="y").read(qpos, qvel)
    np.testing.assert_allclose(got_q, coords, atol=1e-12)
    np.testing.assert_allclose(got_v, rates, atol=1e-5)
    # the same poses of a root body whose local -y faces forward (MyoLeg's): same reading
    offset = neutral_orientation("x", "y").T @ neutral_orientation("-y", "z")
    mats = np.zeros((len(qpos), 9))
    for i, q in enumerate(qpos[:, 3:]):
        mujoco.mju_quat2Mat(mats[i], q)
    quats = np.zeros((len(qpos), 4))
    for i, R in enumerate(mats):
        mujoco.mju_mat2Quat(quats[i], (R.reshape(3, 3) @ offset).ravel())
    turned = np.concatenate([qpos[:, :3], quats], 1)
    spin = np.concatenate([qvel[:, :3], qvel[:, 3:] @ offset], 1)  # body-frame w: T^T w
    got_q2, got_v2 = FreeRoot(0, 0, forward="-y", up="z").read(turned, spin)
    np.testing.assert_allclose(got_q2, coords, atol=1e-12)
    np.testing.assert_allclose(got_v2, rates, atol=1e-5)


def test_the_free_biped_builds_checks_and_its_episodes_outlast_one_step(tmp_path):
    path = write_body(tmp_path)
    assert check_body(str(path)) == {"stand": None, "walk": None}
    env = make_loco_env(load_env_config("stand", body=str(path), num_worlds=2), seed=0)
    td = env.reset()
    p = env.task.l2m.compute(env.sim.buf)["pelvis"]
    np.testing.assert_allclose(p[:, 0], 0.93, atol=1e-9)  # the free body's z
    np.testing.assert_allclose(p[:, 1:], 0.0, atol=1e-9)  # upright, at rest
    for _ in range(3):
        td["action"] = torch.zeros(env.action_spec.shape)
        full, td = env.step_and_maybe_reset(td)
        assert not full["next", "done"].any()


# ---- the muscle groups and effort ------------------------------------------------------------
def test_a_group_reads_the_peak_force_weighted_mean_and_effort_is_scaled_to_22(tmp_path):
    raw = spec()
    for s in "rl":  # hip flexors and extensors as one group of two
        raw["muscle_groups"][s] = {"HFL": [f"hfl_{s}", f"glu_{s}"], "VAS": [f"vas_{s}"],
                                   "SOL": [f"sol_{s}"], "TA": [f"ta_{s}"]}
    path = write_body(tmp_path, raw)
    text = scene().replace('name="glu_r" joint="hip_flexion_r" gear="0.05" force="800"',
                           'name="glu_r" joint="hip_flexion_r" gear="0.05" force="2400"')
    (tmp_path / "biped.xml").write_text(text)
    l2m = L2MBody(load_body(tmp_path / "biped.xml", yaml.safe_load(path.read_text())))
    m = l2m.model
    buf = {k: np.zeros((1, n)) for k, n in (("qpos", m.nq), ("qvel", m.nv), ("act", m.na),
           ("actuator_force", m.nu), ("actuator_length", m.nu), ("actuator_velocity", m.nu),
           ("sensordata", m.nsensordata))}
    hfl, glu = m.actuator("hfl_r").id, m.actuator("glu_r").id
    buf["actuator_force"][0, [hfl, glu]] = [-400.0, -600.0]  # 0.5 F0 and 0.25 F0
    buf["act"][0, [m.actuator_actadr[hfl], m.actuator_actadr[glu]]] = [1.0, 0.0]
    q = l2m.compute(buf)
    group = q["r_leg"][0, 11:].reshape(11, 3)
    assert group[2, 0] == pytest.approx(1000.0 / 3200.0)  # sum F / sum F0
    assert q["act_l2m"][0, 2] == pytest.approx(800.0 / 3200.0)  # F0-weighted activation
    assert group[0, 0] == 0.0 and group[1, 0] == 0.0  # empty groups read 0
    assert q["activation"][0, 0] == pytest.approx(np.sqrt(22 / 10))  # effort_muscles: 22


# ---- the mistakes, each one BodySpecError naming the key ----------------------------------------
def test_a_free_root_without_the_root_key_is_refused_naming_the_key(tmp_path):
    with pytest.raises(BodySpecError, match=r"root: its root is the free joint 'root', whose "
                                            r"body's forward and up axes the YAML must name; "
                                            r"add e\.g\. root: \{free: root, forward: -y, up: z\}"):
        l2m_of(tmp_path, spec(root=None))


def test_free_root_keys_are_checked(tmp_path):
    with pytest.raises(BodySpecError, match=r"root.forward: 'w' is not an axis"):
        l2m_of(tmp_path, spec(root={"free": "root", "forward": "w"}))
    with pytest.raises(BodySpecError, match=r"root.free: joint 'hip_flexion_r' is not a free"):
        l2m_of(tmp_path, spec(root={"free": "hip_flexion_r"}))


def test_feet_on_an_unnamed_ground_are_refused_naming_floor_geom(tmp_path):
    # MyoSuite's scene: the feet stand on an unnamed pedestal, the named floor lies below it
    ground = ('<geom type="box" size="1 1 0.2" pos="0 0 -0.2" contype="0" conaffinity="1"/>'
              '<geom name="floor" type="plane" size="10 10 0.1" pos="0 0 -0.4" contype="0" '
              'conaffinity="1"/>')
    with pytest.raises(BodySpecError, match=r"floor_geom: at the keyframe the feet stand on "
                                            r"geom #0 \(an unnamed box of body 'world'\), not "
                                            r"on the floor geom 'floor'"):
        l2m_of(tmp_path, ground=ground)
    named = ('<geom name="ground" type="plane" size="10 10 0.1" contype="0" conaffinity="1"/>')
    with pytest.raises(BodySpecError, match=r"floor_geom: the MJCF has no geom named 'floor'"):
        l2m_of(tmp_path, spec(floor_geom=None), ground=named,
               grf=GRF.replace('geom1="floor"', 'geom1="ground"'))
    l2m_of(tmp_path, spec(floor_geom="ground"), ground=named,  # the key fixes it
           grf=GRF.replace('geom1="floor"', 'geom1="ground"'))


def test_grf_sensors_that_are_not_net_contact_forces_are_refused(tmp_path):
    touch = '<touch name="grf_{s}" site="imu"/>'  # MyoLeg's foot sensors are touch sensors
    with pytest.raises(BodySpecError, match=r"grf_sensors.r: sensor 'grf_r' is not a 3-D net "
                                            r"contact force; make it <contact name=\"grf_r\" "
                                            r"geom1=\"floor\" subtree2=\"calcn_r\""):
        l2m_of(tmp_path, grf=touch)
    with pytest.raises(BodySpecError, match=r"grf_sensors.l: missing; the L2M state needs"):
        l2m_of(tmp_path, spec(grf_sensors={"r": "grf_r"}))
    elsewhere = GRF.replace('subtree2="calcn_{s}"', 'subtree2="torso"')  # reads 0 standing
    with pytest.raises(BodySpecError, match=r"grf_sensors: the feet put \d\.\d\d body weights on "
                                            r"'floor' but the sensors read 0.00; make them "
                                            r"<contact name=\"grf_r\""):
        l2m_of(tmp_path, grf=elsewhere)


def test_a_missing_head_site_names_env_parts_head_and_the_line_to_add(tmp_path):
    path = write_body(tmp_path, head="")
    problems = task_problems("walk", str(path))
    assert problems == [
        "env.parts.head: the Walk task tracks the site 'head', not in body freebiped; add "
        '<site name="head"/> to the head body of the MJCF or set env.parts.head']
    assert task_problems("stand", str(path)) == []  # Stand does not track it
    with pytest.raises(BodySpecError, match=r"\(env.parts.head\)"):
        build_task(load_env_config("walk", body=str(path), num_worlds=1))


def test_a_missing_imu_framequat_names_the_key_and_the_sensor_line(tmp_path):
    path = write_body(tmp_path, spec(imu={"site": "imu"}), quat="")
    assert task_problems("walk", str(path)) == [
        "imu.framequat: the Walk task reads the pelvis orientation from a <framequat> sensor "
        "named 'imu_quat', not in body freebiped; add <framequat name=\"imu_quat\" "
        "objtype=\"site\" objname=\"imu\"/> to the MJCF and imu: {framequat: imu_quat} to the "
        "YAML"]
    with pytest.raises(BodySpecError, match=r"imu.framequat: sensor 'imu_quat' not found: add "
                                            r"<framequat name=\"imu_quat\" objtype=\"site\" "
                                            r"objname=\"imu\"/>"):
        l2m_of(tmp_path, quat="")  # the YAML names it, the MJCF lacks it


def test_muscles_in_no_group_are_refused_naming_muscle_groups(tmp_path):
    with pytest.raises(BodySpecError, match=r"muscle_groups: muscles hfl_r, glu_r, vas_r, "
                                            r"sol_r, ta_r, hfl_l, \.\.\. \(10 of 10\) have no "
                                            r"L2M2019 name"):
        l2m_of(tmp_path, spec(muscle_groups=None))
    raw = spec()
    raw["muscle_groups"]["l"].pop("TA")
    with pytest.raises(BodySpecError, match=r"muscle_groups: muscles \['ta_l'\] are in no "
                                            r"group"):
        l2m_of(tmp_path, raw)
    raw = spec()
    raw["muscle_groups"]["r"]["HAB"] = ["abductor_r"]
    with pytest.raises(BodySpecError, match=r"muscle_groups.r.HAB: 'abductor_r' is not under "
                                            r"muscles"):
        l2m_of(tmp_path, raw)


def test_a_knee_positive_in_flexion_needs_signs_knee(tmp_path):
    with pytest.raises(BodySpecError, match=r"cannot read it: signs.knee: joint 'knee_angle_r' "
                                            r"has range \[0.00, 2.40\], positive in flexion; the "
                                            r"L2M state reads the knee negative in flexion "
                                            r"\(L2M2019's sense\): add signs: \{knee: -1\}$"):
        l2m_of(tmp_path, knee="0 2.4")
    l2m = l2m_of(tmp_path, spec(signs={"knee": -1}), knee="0 2.4")
    buf = {"qpos": np.zeros((1, l2m.model.nq)), "qvel": np.zeros((1, l2m.model.nv))}
    buf["qpos"][0, l2m.model.joint("knee_angle_r").qposadr[0]] = 0.5  # flexed
    q = l2m.compute({**buf, "act": np.zeros((1, l2m.model.na)),
                     **{k: np.zeros((1, l2m.model.nu)) for k in
                        ("actuator_force", "actuator_length", "actuator_velocity")},
                     "sensordata": np.zeros((1, l2m.model.nsensordata))})
    assert q["r_leg"][0, 5] == pytest.approx(-0.5)  # L2M knee extension: negative when flexed


def test_a_start_below_the_fall_height_is_refused_not_run_one_step_at_a_time(tmp_path):
    path = write_body(tmp_path, height=0.55)
    with pytest.raises(BodySpecError, match=r"the pelvis height at the start \(its free root "
                                            r"body's z, keyframe 'standing'\) is 0.550 m, below "
                                            r"env.fall_height=0.6: every episode would end after "
                                            r"one step"):
        build_task(load_env_config("stand", body=str(path), num_worlds=1))
    assert "below env.fall_height=0.6" in task_problems("walk", str(path))[0]


def test_a_misspelt_key_is_named_with_the_close_one(tmp_path):
    raw = spec(sign={"knee": -1})
    with pytest.raises(BodySpecError, match=r"unknown key 'sign': did you mean 'signs'\?"):
        l2m_of(tmp_path, raw)


def test_named_root_roles_read_as_the_default_and_signs_flip_them():
    models = assets_dir() / "models"
    raw = yaml.safe_load((models / "bodies/gait14dof22musc.yaml").read_text())
    default = L2MBody(load_body(models / "gait14dof22musc.xml", raw))
    roles = {"forward": "pelvis_tx", "up": "pelvis_ty", "lateral": "pelvis_tz",
             "pitch": "pelvis_tilt", "roll": "pelvis_list", "yaw": "pelvis_rotation"}
    named = L2MBody(load_body(models / "gait14dof22musc.xml", {**raw, "root": roles}))
    flipped = L2MBody(load_body(models / "gait14dof22musc.xml",
                                {**raw, "root": roles, "signs": {"lateral": -1}}))
    m = default.model
    rng = np.random.default_rng(0)
    q, v = rng.normal(size=(4, m.nq)), rng.normal(size=(4, m.nv))
    np.testing.assert_array_equal(named.root(q, v)[0], default.root(q, v)[0])
    np.testing.assert_array_equal(flipped.root(q, v)[0][:, 2], -default.root(q, v)[0][:, 2])
    with pytest.raises(BodySpecError, match=r"root.pitch: joint 'pelvis_tx' is not a hinge"):
        load_body(models / "gait14dof22musc.xml", {**raw, "root": {**roles, "pitch": "pelvis_tx"}})
