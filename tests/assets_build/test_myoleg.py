"""MyoSuite's MyoLeg converted into a loco body (`loco.assets_build.myoleg`), when the
``myo-sim`` package is installed (``pip install --no-deps myo-sim==0.2.4``): it checks for
Stand and Walk, all 80 muscles reach the observation, and zero-excitation episodes last."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch
import yaml

pytest.importorskip("myo_sim")

from loco.assets_build.check import check_body  # noqa: E402
from loco.assets_build.myoleg import MUSCLE_GROUPS, convert  # noqa: E402
from loco.envs.body import load_body  # noqa: E402
from loco.envs.gym_task import load_env_config  # noqa: E402
from loco.envs.l2m_state import L2MBody  # noqa: E402
from loco.envs.mujoco_batch import make_loco_env  # noqa: E402
from loco.envs.tasks.imu import quat_to_rpy  # noqa: E402


@pytest.fixture(scope="module")
def myoleg(tmp_path_factory):
    """(scene, body YAML) written by the converter."""
    return convert(tmp_path_factory.mktemp("myoleg"))


def test_the_converted_body_checks_for_stand_and_walk(myoleg):
    scene, spec = myoleg
    raw = yaml.safe_load(spec.read_text())
    assert raw["provenance"]["package"] == "myo-sim" and raw["provenance"]["version"]
    assert "Apache" in raw["provenance"]["licence"]
    assert check_body(str(spec)) == {"stand": None, "walk": None}


def test_every_one_of_the_80_muscles_reaches_the_l2m_muscle_block(myoleg):
    scene, spec = myoleg
    body = load_body(scene, yaml.safe_load(spec.read_text()))
    assert len(body.muscles) == 80
    grouped = [n for side in body.muscle_groups.values() for g in side.values() for n in g]
    assert sorted(grouped) == sorted(body.muscles)  # each muscle in exactly one group
    assert sum(len(names) for names, _ in MUSCLE_GROUPS.values()) == 40
    l2m = L2MBody(body)
    m = body.model
    # row i: muscle i alone pulls at its peak force; its group's force reads a share of it
    n = len(body.muscle_ids)
    buf = {"qpos": np.tile(m.key_qpos[0], (n, 1)), "qvel": np.zeros((n, m.nv)),
           "act": np.zeros((n, m.na)), "actuator_force": np.zeros((n, m.nu)),
           "actuator_length": np.zeros((n, m.nu)), "actuator_velocity": np.zeros((n, m.nu)),
           "sensordata": np.zeros((n, m.nsensordata))}
    buf["actuator_force"][np.arange(n), body.muscle_ids] = -l2m.f0[body.muscle_ids]
    q = l2m.compute(buf)
    forces = np.concatenate([q["r_leg"][:, 11::3], q["l_leg"][:, 11::3]], 1)  # [80, 22]
    assert ((forces > 0).sum(1) == 1).all()  # every muscle shows in exactly one group
    assert (forces > 0).any(0).all()  # and every group shows some muscle


def test_the_muscle_block_is_non_zero_and_zero_excitation_episodes_outlast_one_step(myoleg):
    scene, spec = myoleg
    for task in ("stand", "walk"):
        env = make_loco_env(load_env_config(task, body=str(spec), num_worlds=2), seed=0)
        td = env.reset()
        for _ in range(3):  # some excitation: every group's force, length (and velocity)
            td["action"] = torch.full(env.action_spec.shape, 0.3)
            _, td = env.step_and_maybe_reset(td)
        q = env.task.l2m.compute(env.sim.buf)
        block = np.concatenate([q["r_leg"][:, 11:], q["l_leg"][:, 11:]], 1)  # 2 x 33
        if task == "stand":  # Stand observes force and length, not velocity
            block = np.delete(block, np.s_[2::3], axis=1)
        assert (block != 0).all(), task
        td, lengths = env.reset(), []
        for _ in range(200):
            td["action"] = torch.zeros(env.action_spec.shape)
            full, td = env.step_and_maybe_reset(td)
            done = full["next", "done"][:, 0]
            lengths += full["next", "step_count"][done, 0].tolist()
            if lengths:
                break
        assert lengths and min(lengths) > 1, (task, lengths)
        env.close()


def test_the_imu_and_the_l2m_pelvis_agree_on_pitch_and_roll(myoleg):
    scene, spec = myoleg
    env = make_loco_env(load_env_config("walk", body=str(spec), num_worlds=3), seed=0)
    env.reset()
    sim, task = env.sim, env.task
    m = task.model
    qpos = np.tile(m.key_qpos[0], (3, 1))
    turn = np.zeros((3, 4))
    for i, (axis, angle) in enumerate((((0, 1, 0), 0.2), ((1, 0, 0), 0.15), ((0, 0, 1), 0.3))):
        mujoco.mju_axisAngle2Quat(turn[i], np.array(axis, float), angle)
        mujoco.mju_mulQuat(turn[i], turn[i].copy(), qpos[i, 3:7])
    qpos[:, 3:7] = turn
    sim.reset_worlds(np.arange(3), qpos, np.zeros((3, m.nv)), np.zeros((3, m.na)))
    q = task.l2m.compute(sim.buf)
    rpy = quat_to_rpy(sim.buf["sensordata"][:, task.quat_adr:task.quat_adr + 4])
    np.testing.assert_allclose(q["pelvis"][0, 1], 0.2, atol=1e-9)  # pitch + forward
    np.testing.assert_allclose(q["pelvis"][1, 2], 0.15, atol=1e-9)  # roll + to the right
    np.testing.assert_allclose(q["yaw"][2], 0.3, atol=1e-9)  # yaw + to the left
    np.testing.assert_allclose(rpy[[0, 1, 2], [1, 0, 2]], [0.2, 0.15, 0.3], atol=1e-6)
    env.close()
