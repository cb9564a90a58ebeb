"""`env=walk_l2m2019` against osim-rl's own code, term by term, on the same states.

osim-rl 3.0.11 (PyPI sdist, Apache-2.0) drives OpenSim, which is not installed. `.ci/run`
puts it in a folder of its own, off the import path (``pip install --no-deps --target
<venv>/osim-rl osim-rl==3.0.11``: its sdist also ships top-level ``envs`` and ``cmaes``
packages, the latter shadowing optuna's); ``LOCO_OSIM_RL`` names another folder. Without
it the tests skip. its ``L2M2019Env`` runs here on a stand-in for the OpenSim
model whose state description is read off loco's MuJoCo worlds after each step (this file's
`state_desc`, written from the MuJoCo data and the OpenSim muscle parameters, independently
of loco's L2M state code). Everything else is osim-rl's: its reset, step, action mapping,
observation vector, target field (SciPy's removed ``interp2d`` replaced by the bilinear
``RectBivariateSpline`` SciPy names as its replacement, and one ``np.diff`` made a scalar
for NumPy 2), footstep bookkeeping, both rounds'
rewards and its done flag. Its random draws come from a copy of loco's field generator, so
both draw the same sinks.
"""

from __future__ import annotations

import copy
import json
import os
import sys
import types
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
import torch
from conftest import make_cfg

from loco.envs import make_env
from loco.paths import assets_dir

OSIM_RL = Path(os.environ.get("LOCO_OSIM_RL", Path(sys.prefix) / "osim-rl"))
pytestmark = pytest.mark.skipif(
    not (OSIM_RL / "osim" / "env" / "osim.py").is_file(),
    reason=f"osim-rl not in {OSIM_RL} (pip install --no-deps --target {OSIM_RL} "
           "osim-rl==3.0.11)")

SIDES = ("r", "l")
L2M = ("abd", "add", "iliopsoas", "glut_max", "hamstrings", "rect_fem", "vasti", "bifemsh",
       "gastroc", "soleus", "tib_ant")
OSIM = ("HAB", "HAD", "HFL", "GLU", "HAM", "RF", "VAS", "BFSH", "GAS", "SOL", "TA")


# ---- osim-rl with OpenSim, gym and interp2d stood in for ----------------------------------
class _Interp2d:
    """SciPy's interp2d(x, y, z, kind="linear") on a regular grid (removed in SciPy 1.14):
    a degree-1 spline through the nodes, clamped to the grid outside it, as interp2d was."""

    def __init__(self, x, y, z, kind="linear"):
        from scipy.interpolate import RectBivariateSpline

        assert kind == "linear"
        self.f = RectBivariateSpline(x, y, np.asarray(z).T, kx=1, ky=1, s=0)

    def __call__(self, x, y):
        return np.atleast_1d(self.f.ev(x, y))


class _Absorb:
    """Accepts any OpenSim call osim-rl's reset makes on its model and state."""

    def __getattr__(self, name):
        return _Absorb()

    def __call__(self, *a, **k):
        return _Absorb()

    def __setitem__(self, k, v):
        pass


class FakeOsimModel(_Absorb):
    """osim-rl's ``OsimModel`` seam: `integrate` moves on to the state loco stepped to."""

    def __init__(self):
        self.__dict__.update(stepsize=0.01, istep=0, desc=None, next_desc=None, actions=[])

    def get_state_desc(self):
        return self.desc

    def actuate(self, action):
        self.actions.append(np.asarray(action, float))

    def integrate(self):
        self.istep += 1
        self.desc = self.next_desc


@pytest.fixture(scope="module")
def osim_env_cls():
    """osim-rl's modules, imported from its folder with OpenSim and gym stood in for; the
    import path and module table are as they were afterwards."""
    before = set(sys.modules)
    gym = types.ModuleType("gym")
    gym.Env = object
    gym.spaces = types.ModuleType("gym.spaces")
    gym.spaces.Box = lambda lo, hi: (lo, hi)
    sys.modules.update({"opensim": types.ModuleType("opensim"), "gym": gym,
                        "gym.spaces": gym.spaces})
    sys.path.insert(0, str(OSIM_RL))
    try:
        from envs.target import v_tgt_field
        from osim.env.osim import L2M2019Env

        v_tgt_field.interpolate = SimpleNamespace(interp2d=_Interp2d)
        yield L2M2019Env, v_tgt_field
    finally:
        sys.path.remove(str(OSIM_RL))
        for k in set(sys.modules) - before:
            sys.modules.pop(k, None)


class _Random:
    """numpy.random as osim-rl's field calls it, drawing from a given Generator."""

    def __init__(self, gen):
        self.gen = gen

    def uniform(self, lo, hi):
        return self.gen.uniform(lo, hi)

    def seed(self, s):
        raise AssertionError("osim-rl reseeded its field")


def make_osim(cls, v_tgt_field, difficulty: int, gen, fibres: dict):
    v_tgt_field.np = SimpleNamespace(**{k: getattr(np, k) for k in dir(np)
                                        if not k.startswith("__")})
    v_tgt_field.np.random = _Random(gen)
    # its amplitude rule writes np.diff(v_amp_rng), a 1-element array, into one array
    # element, which NumPy 2 refuses: the same difference as a scalar
    v_tgt_field.np.diff = lambda a: np.diff(a)[0]
    o = cls.__new__(cls)
    o.osim_model = FakeOsimModel()
    o.spec = SimpleNamespace(timestep_limit=None)
    o.footstep = {"n": 0, "new": False, "r_contact": 1, "l_contact": 1}
    o.prev_state_desc = None
    o.set_difficulty(difficulty)
    o.Fmax = {f"{s}_leg": {M: fibres[f"{m}_{s}"]["fmax"] for M, m in zip(OSIM, L2M)}
              for s in SIDES}
    o.lopt = {f"{s}_leg": {M: fibres[f"{m}_{s}"]["l_opt"] for M, m in zip(OSIM, L2M)}
              for s in SIDES}
    o.vtgt = v_tgt_field.VTgtField(visualize=False, version=difficulty, dt=0.01)

    def reward():  # round 1's success step on which no footstep is paid raises in osim-rl
        before = copy.deepcopy(o.d_reward)
        try:
            return cls.get_reward(o)
        except UnboundLocalError:  # (its reward_footstep_0 is unbound): pay the +10 alone
            o.d_reward = before
            limit, o.spec.timestep_limit = o.spec.timestep_limit, float("inf")
            try:
                return cls.get_reward(o) + 10
            finally:
                o.spec.timestep_limit = limit

    o.get_reward = reward
    return o


# ---- the state osim-rl reads, from the MuJoCo data ----------------------------------------
def state_desc(m: mujoco.MjModel, d: mujoco.MjData, fibres: dict) -> dict:
    def q(name):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        return (float(d.qpos[m.jnt_qposadr[j]]), float(d.qvel[m.jnt_dofadr[j]])) \
            if j >= 0 else (0.0, 0.0)

    root = [q(n) for n in ("pelvis_tilt", "pelvis_list", "pelvis_rotation",
                           "pelvis_tx", "pelvis_ty", "pelvis_tz")]
    out = {"joint_pos": {"ground_pelvis": [p for p, _ in root]},
           "joint_vel": {"ground_pelvis": [v for _, v in root]},
           "body_pos": {"pelvis": [p for p, _ in root[3:]]},
           "body_vel": {"pelvis": [v for _, v in root[3:]]},
           "forces": {}, "muscles": {}}
    for s in SIDES:
        for joint, coords in (("hip", ("hip_flexion", "hip_adduction")), ("knee", ("knee_angle",)),
                              ("ankle", ("ankle_angle",))):
            vals = [q(f"{c}_{s}") for c in coords]
            out["joint_pos"][f"{joint}_{s}"] = [p for p, _ in vals] + [0.0]
            out["joint_vel"][f"{joint}_{s}"] = [v for _, v in vals] + [0.0]
        fx, fy, fz = d.sensor(f"grf_{s}").data[:3]  # on the foot, MuJoCo world (x, y left, z up)
        # OpenSim's contact record: the force on the ground, x forward, y up, z right
        out["forces"][f"foot_{s}"] = [-fx, -fz, fy, 0.0, 0.0, 0.0]
    for a in range(m.nu):
        name = m.actuator(a).name
        p = fibres[name]
        x = max(d.actuator_length[a] - p["l_slack"], 0.01 * p["l_opt"])
        lf = float(np.hypot(x, p["l_opt"] * np.sin(p["pennation"])))
        cos_a = x / lf
        out["muscles"][name] = {
            "activation": float(d.act[m.actuator_actadr[a]]), "fiber_length": lf,
            "fiber_velocity": float(d.actuator_velocity[a]) * cos_a,
            "fiber_force": -float(d.actuator_force[a]) / cos_a}
    return out


# ---- one run, both sides ------------------------------------------------------------------
def run(cls, v_tgt_field, difficulty: int, steps: int, seed: int, drive=None) -> dict:
    """Step loco's env and osim-rl's on the same random actions and states; every
    difference is returned as a message (none: conformant). ``drive(task, data)``, if given,
    moves the pelvis after each physics step (both sides then read the moved state)."""
    fibres = json.loads((assets_dir() / "models/reference/l2m2019_fibres.json").read_text())
    fibres = fibres["muscles"]
    env = make_env(make_cfg("env=walk_l2m2019", f"env.difficulty={difficulty}").env, seed=seed)
    task, sim = env.task, env.sim
    m, d = sim.model, sim.datas[0]
    o = make_osim(cls, v_tgt_field, difficulty, copy.deepcopy(task.field.rng), fibres)
    physics_step, stepped = sim.step, {}

    def step_and_read(ctrl):  # the state after the step, before a done world is reset
        out = physics_step(ctrl)
        if drive is not None:
            drive(task, sim)
        stepped["desc"] = state_desc(m, d, fibres)
        return out

    sim.step = step_and_read
    rng = np.random.default_rng(seed)
    problems = []
    stats = {"episodes": 1, "footsteps": 0, "targets": 0, "successes": 0, "steps": steps}

    def compare(label, got, ref, tol=1e-5):
        got, ref = np.broadcast_arrays(np.atleast_1d(np.asarray(got, float)),
                                       np.atleast_1d(np.asarray(ref, float)))
        bad = ~np.isclose(got, ref, rtol=tol, atol=tol)
        if bad.any() and len(problems) < 20:
            i = np.flatnonzero(bad)[:5]
            problems.append(f"d{difficulty} {label}: at {i.tolist()} loco {got[i]} "
                            f"osim-rl {ref[i]}")

    def osim_reset():
        o.osim_model.desc = state_desc(m, d, fibres)
        return np.array(o.reset(obs_as_dict=False))

    td = env.reset()
    compare("reset observation", td["observation"][0].numpy(), osim_reset())
    for t in range(steps):
        action = rng.uniform(0, 1, (1, 22)).astype(np.float32)
        td["action"] = torch.from_numpy(action)
        td, nxt = env.step_and_maybe_reset(td)
        step = td["next"]
        o.osim_model.next_desc = stepped["desc"]
        obs, reward, done, _ = o.step(action[0].astype(float), obs_as_dict=False)
        compare(f"step {t} observation", step["observation"][0].numpy(), obs)
        compare(f"step {t} reward", step["reward"][0, 0].item(), reward, 1e-4)
        compare(f"step {t} muscle order", task.to_ctrl(action.astype(float))[0],
                o.osim_model.actions[-1])
        if bool(step["done"].item()) != bool(done):
            problems.append(f"d{difficulty} step {t}: done loco {step['done'].item()} "
                            f"osim-rl {done}")
        stats["footsteps"] += int(o.footstep["new"])
        stats["targets"] += int(o.flag_new_v_tgt_field)
        if done:
            stats["successes"] += int(o.osim_model.istep >= o.spec.timestep_limit
                                      and not o.is_done())
            stats["episodes"] += 1
            compare(f"step {t} reset observation", nxt["observation"][0].numpy(), osim_reset())
        else:  # the footstep accumulators (a reset zeroes both)
            acc = o.d_reward["footstep"]
            compare(f"step {t} footstep duration", task.acc_t[0], acc["del_t"])
            compare(f"step {t} footstep effort", task.acc_e[0], acc["effort"])
            compare(f"step {t} footstep velocity", task.acc_v[0], np.ravel(acc["del_v"]))
        td = nxt
    env.close()
    return {"problems": problems, **stats}


@pytest.mark.parametrize("difficulty", [0, 1, 2, 3])
def test_random_steps_match_osim_rl(osim_env_cls, difficulty):
    out = run(*osim_env_cls, difficulty, steps=200, seed=difficulty)
    assert not out["problems"], "\n".join(out["problems"])
    assert out["episodes"] > 1 and out["footsteps"] > 0, out


@pytest.mark.slow
@pytest.mark.parametrize("difficulty", [0, 1, 2, 3])
def test_a_thousand_random_steps_match_osim_rl(osim_env_cls, difficulty):
    out = run(*osim_env_cls, difficulty, steps=1000, seed=10 + difficulty)
    assert not out["problems"], "\n".join(out["problems"])


def walk_to_targets(task, sim, speed: float = 1.5) -> None:
    """Test device: carry the pelvis upright at 0.94 m towards the current target at
    ``speed`` m/s after each physics step (the legs stay under their muscles), so episodes
    reach targets and their ends without a policy."""
    m, d = sim.model, sim.datas[0]
    adr = {n: (int(m.jnt_qposadr[m.joint(n).id]), int(m.jnt_dofadr[m.joint(n).id]))
           for n in ("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt", "pelvis_list",
                     "pelvis_rotation")}
    qpos, qvel = d.qpos.copy(), d.qvel.copy()
    here = np.array([qpos[adr["pelvis_tx"][0]], -qpos[adr["pelvis_tz"][0]]])
    to = task.field.p_sink[0] - here if task.field.difficulty else np.array([1.0, 0.0])
    dist = float(np.linalg.norm(to))
    move = to if dist < speed * 0.01 else to / max(dist, 1e-9) * speed * 0.01
    for n, dp in zip(("pelvis_tx", "pelvis_tz"), (move[0], -move[1])):  # tz: rightward
        qpos[adr[n][0]] += dp
        qvel[adr[n][1]] = dp / 0.01
    qpos[adr["pelvis_ty"][0]], qvel[adr["pelvis_ty"][1]] = 0.94, 0.0
    for n in ("pelvis_tilt", "pelvis_list", "pelvis_rotation"):
        qpos[adr[n][0]], qvel[adr[n][1]] = 0.0, 0.0
    sim.reset_worlds([0], qpos[None], qvel[None], d.act.copy()[None])


@pytest.mark.slow
@pytest.mark.parametrize("difficulty,steps", [(1, 1000), (3, 2500)])
def test_targets_and_episode_ends_match_osim_rl(osim_env_cls, difficulty, steps):
    """Round 1's success bonus (difficulty 1) and round 2's targets, +500s and end payout
    (difficulty 3), with the pelvis carried to each target."""
    out = run(*osim_env_cls, difficulty, steps=steps, seed=20 + difficulty,
              drive=walk_to_targets)
    assert not out["problems"], "\n".join(out["problems"])
    assert out["successes"] == 1, out
    if difficulty == 3:  # both targets, and the end payout (more than 5 footsteps)
        assert out["targets"] == 2 and out["footsteps"] > 5, out
