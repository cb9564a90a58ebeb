"""Deterministic rollouts of a checkpoint with the body's kinematics recorded, for the
figures that need more than the actions (paper 000 Fig. 7-8: pelvis path and IMU; paper
002: joint angles vs the reference gait; the rollout video).

`record_rollout(run)` rebuilds the run's policy (`loco.evaluate.load_policy`), runs
`episodes` deterministic episodes in one world of its MuJoCo task (as
`loco.loop.milestones.milestone_report` does for the excitation traces) and saves
`<run>/rollouts/<name>.npz`: per step (after the step) ``qpos``, ``qvel``, ``action``
(excitations), ``joints`` (the body's joint angles, rad), ``pelvis_xyz`` (world),
``ground_xy`` (pelvis in the ground plane: forward, left; m), ``imu_rpy`` (pelvis IMU
roll/pitch/yaw as the walk task reads it, rad), ``grf`` (vertical ground reaction force
of the right and left foot / body weight), ``reward``, and on a Walk task with targets
(difficulty >= 1) ``target_xy`` (the current target, forward/left like ``ground_xy``) and
``targets`` (targets reached so far; both NaN without targets); the body quantities are computed
at the recorded state (``mj_forward`` on qpos, qvel, act); arrays are [episodes, steps, ...]
padded with NaN after each episode's ``lengths``. Names and ``dt`` are stored alongside.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from loco.analysis.runs import RunFolderError, is_run

PathLike = str | Path
CONTACT = 0.05  # vertical GRF / body weight that counts as foot contact (osim-rl)
ARRAYS = ("qpos", "qvel", "action", "joints", "pelvis_xyz", "ground_xy", "imu_rpy", "grf",
          "reward", "target_xy", "targets")
HOW = ("record one with loco.analysis.rollout.record_rollout(run_dir) "
       "(or `python -m loco.evaluate run=<dir> video=true`)")


@dataclass
class Rollout:
    """Recorded episodes (module docs); `episode(key, i)` drops the NaN padding."""

    name: str
    dt: float
    lengths: np.ndarray
    arrays: dict[str, np.ndarray]
    joint_names: list[str] = field(default_factory=list)
    action_names: list[str] = field(default_factory=list)
    env_cfg: dict | None = None

    def episode(self, key: str, i: int = 0) -> np.ndarray:
        if key not in self.arrays:
            raise KeyError(f"rollout {self.name} has no {key!r}; it has {sorted(self.arrays)}.")
        if not 0 <= i < len(self.lengths):
            raise IndexError(f"episode {i} out of range: {self.name} has {len(self.lengths)}.")
        return self.arrays[key][i, : int(self.lengths[i])]

    def as_traces(self):
        """The excitations as `MilestoneTraces` (for `plots.excitation_heatmap`)."""
        from loco.analysis.runs import MilestoneTraces

        return MilestoneTraces(self.name, self.lengths, self.arrays["action"],
                               self.action_names or None)

    def joint(self, name: str, i: int = 0) -> np.ndarray:
        if name not in self.joint_names:
            raise KeyError(f"rollout {self.name} has no joint {name!r}; it has "
                           f"{self.joint_names}.")
        return self.episode("joints", i)[:, self.joint_names.index(name)]


def save_rollout(path: PathLike, rollout: Rollout) -> Path:
    """Write a `Rollout` to an .npz (what `load_rollout` reads)."""
    import json

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"dt": rollout.dt, "joint_names": rollout.joint_names,
            "action_names": rollout.action_names, "env_cfg": rollout.env_cfg}
    np.savez_compressed(path, lengths=rollout.lengths, meta=np.array(json.dumps(meta)),
                        **rollout.arrays)
    return path


def rollout_path(path: PathLike, name: str = "rollout") -> Path:
    """`<run>/rollouts/<name>.npz` for a run folder; an .npz path as it is."""
    p = Path(path)
    return p if p.suffix == ".npz" else p / "rollouts" / f"{name}.npz"


def load_rollout(path: PathLike, name: str = "rollout") -> Rollout:
    """A rollout from an .npz or a run folder (`rollouts/<name>.npz`); a clear error
    naming how to record one when it is not there."""
    import json

    file = rollout_path(path, name)
    if not file.is_file():
        where = f"{path} has no rollouts/{name}.npz" if Path(path).suffix != ".npz" else \
            f"{file} does not exist"
        raise RunFolderError(f"{where}; {HOW}.")
    with np.load(file) as data:
        if "lengths" not in data or "meta" not in data:
            raise RunFolderError(f"{file} was not written by loco.analysis.rollout; {HOW}.")
        meta = json.loads(str(data["meta"]))
        arrays = {k: data[k].astype(float) for k in data.files if k in ARRAYS}
        return Rollout(file.stem, float(meta["dt"]), data["lengths"].astype(float), arrays,
                       list(meta.get("joint_names") or []), list(meta.get("action_names") or []),
                       meta.get("env_cfg"))


# ---- recording -------------------------------------------------------------------------
class BodyProbe:
    """Reads the recorded quantities of one MuJoCo task body from (qpos, qvel, act)."""

    def __init__(self, task) -> None:
        import mujoco

        from loco.envs.l2m_state import G

        self.task, self.model, body = task, task.model, task.body
        m = self.model
        self.data = mujoco.MjData(m)
        self.joint_names = list(body.joints)
        self.joint_qpos = np.asarray(body.joint_qpos, int)
        parts = dict(task.cfg.get("parts") or {})
        self.pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, parts.get("pelvis", "pelvis"))
        if self.pelvis < 0:
            self.pelvis = 1 if m.nbody > 1 else 0  # the first body below the world
        quat = body.imu.get("framequat")
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, quat) if quat else -1
        self.quat_adr = int(m.sensor_adr[sid]) if sid >= 0 else None
        self.weight = float(m.body_subtreemass[0]) * G
        self.up = int(np.argmax(np.abs(m.opt.gravity)))
        root = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
                for n in ("pelvis_tx", "pelvis_tz")}
        self.root = ({k: int(m.jnt_qposadr[j]) for k, j in root.items()}
                     if min(root.values()) >= 0 else None)

    def read(self, qpos: np.ndarray, qvel: np.ndarray, act: np.ndarray) -> dict[str, np.ndarray]:
        import mujoco

        from loco.envs.body import foot_grf
        from loco.envs.tasks.walk import quat_to_rpy

        m, d = self.model, self.data
        d.qpos[:], d.qvel[:] = qpos, qvel
        if m.na:
            d.act[:] = act
        mujoco.mj_forward(m, d)
        xyz = d.xpos[self.pelvis].copy()
        if self.root is not None:  # OpenSim ground: x forward, z right -> (forward, left)
            ground = np.array([qpos[self.root["pelvis_tx"]], -qpos[self.root["pelvis_tz"]]])
        else:
            ground = np.delete(xyz, self.up)
        rpy = (quat_to_rpy(d.sensordata[None, self.quat_adr:self.quat_adr + 4])[0]
               if self.quat_adr is not None else np.full(3, np.nan))
        sides = [s for s in ("r", "l") if s in self.task.body.feet]
        grf = np.array([foot_grf(self.task.body, d, s)[self.up] * -np.sign(
            m.opt.gravity[self.up]) / self.weight for s in sides]) if len(sides) == 2 \
            else np.full(2, np.nan)
        return {"joints": qpos[self.joint_qpos].copy(), "pelvis_xyz": xyz, "ground_xy": ground,
                "imu_rpy": rpy, "grf": grf}


def record_rollout(run: PathLike, name: str = "rollout", episodes: int = 1,
                   checkpoint: str = "auto", max_steps: int | None = None,
                   device: str = "cpu", seed_offset: int = 3_000_017,
                   env_overrides: dict | None = None, out_dir: PathLike | None = None) -> Path:
    """Roll out a run's checkpoint deterministically in one world and save the traces
    (module docs) to `<run>/rollouts/<name>.npz`; returns the file. Needs a loco MuJoCo
    task env (env=stand, walk, walk_imu, walk_planar, amputee_walk); `env_overrides` go
    on top of the evaluation env's config (e.g. {"reference_init": 1.0}: start mid-gait);
    `out_dir`: save under `<out_dir>/rollouts/` instead (e.g. for a registered agent)."""
    import torch
    from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

    from loco.evaluate import load_policy

    run_dir = Path(run)
    if not is_run(run_dir):
        raise RunFolderError(f"{run_dir} is not a run folder (no config.yaml).")
    if not (run_dir / "checkpoints").is_dir():
        raise RunFolderError(f"{run_dir} has no checkpoints/; it is written by training "
                             "(`python -m loco.train`, checkpoints/last.pt at the end).")
    loaded = load_policy(run_dir, checkpoint, device)
    env = loaded.make_env(seed_offset, single_world=True, **(env_overrides or {}))
    base = getattr(env, "base_env", env)
    if getattr(base, "sim", None) is None:
        env.close()
        raise RunFolderError(
            f"{run_dir}: env {loaded.cfg.env.get('name')!r} is not a loco MuJoCo task, so "
            "there is no body to record (joint angles, pelvis, IMU); train on env=walk, "
            "walk_imu, walk_planar, stand or amputee_walk.")
    probe = BodyProbe(base.task)
    sim = base.sim
    field = getattr(base.task, "field", None)
    steering = field is not None and bool(field.difficulty)
    limit = int(max_steps or loaded.cfg.env.get("max_episode_steps") or 1000)
    episodes_out: list[dict[str, list[np.ndarray]]] = []
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        for _ in range(int(episodes)):
            rec: dict[str, list[np.ndarray]] = {k: [] for k in ARRAYS}
            td = env.reset()
            for _ in range(limit):
                td = loaded.policy(td)
                td = env.step(td)
                qpos, qvel, act = (sim.buf[k][0].copy() for k in ("qpos", "qvel", "act"))
                rec["qpos"].append(qpos)
                rec["qvel"].append(qvel)
                rec["action"].append(td["action"].reshape(-1).cpu().numpy())
                rec["reward"].append(td["next", "reward"].reshape(-1)[:1].cpu().numpy())
                for k, v in probe.read(qpos, qvel, act).items():
                    rec[k].append(v)
                rec["target_xy"].append(field.p_sink[0].copy() if steering
                                        else np.full(2, np.nan))
                rec["targets"].append(np.array([field.reached([0])[0] if steering else np.nan]))
                if bool(td["next", "done"].any()):
                    break
                td = step_mdp(td)
            episodes_out.append(rec)
    env.close()
    lengths = np.array([len(r["qpos"]) for r in episodes_out], float)
    arrays = {}
    for k in ARRAYS:
        first = np.asarray(episodes_out[0][k][0])
        out = np.full((len(episodes_out), int(lengths.max()), *first.shape), np.nan, np.float32)
        for i, r in enumerate(episodes_out):
            out[i, : len(r[k])] = np.stack(r[k])
        arrays[k] = out
    arrays["reward"] = arrays["reward"][..., 0]
    arrays["targets"] = arrays["targets"][..., 0]
    import mujoco

    m = probe.model
    actions = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
    from omegaconf import OmegaConf

    rollout = Rollout(name, float(base.task.control_dt), lengths, arrays, probe.joint_names,
                      actions, OmegaConf.to_container(loaded.cfg.env, resolve=True))
    return save_rollout(rollout_path(out_dir or run_dir, name), rollout)


def ensure_rollouts(path: PathLike, name: str = "rollout", record: bool = True,
                    **kw) -> dict[str, Path]:
    """`{run name: rollouts/<name>.npz}` for a run or every run of a sweep, recording the
    missing ones with `record_rollout(run, name, **kw)` when `record` (else an error)."""
    from loco.analysis.runs import find_runs

    out = {}
    for run, folder in find_runs(path).items():
        file = rollout_path(folder, name)
        if not file.is_file():
            if not record:
                raise RunFolderError(f"{folder} has no rollouts/{name}.npz; {HOW}.")
            file = record_rollout(folder, name, **kw)
        out[run] = file
    return out


# ---- gait cycles -----------------------------------------------------------------------
def heel_strikes(grf: np.ndarray, threshold: float = CONTACT, min_gap: int = 20,
                 min_swing: int = 5) -> np.ndarray:
    """Steps where one foot's vertical GRF (/ body weight) rises above `threshold`
    (contact onsets) after at least `min_swing` steps without contact, and at least
    `min_gap` steps after the previous strike (contact chatter is not a new step)."""
    contact = np.nan_to_num(np.asarray(grf, float)) > threshold
    onsets = np.flatnonzero(contact[1:] & ~contact[:-1]) + 1
    keep: list[int] = []
    for k in onsets:
        if contact[max(0, k - min_swing):k].any():
            continue
        if not keep or k - keep[-1] >= min_gap:
            keep.append(int(k))
    return np.asarray(keep, int)


def gait_cycles(grf_left: np.ndarray, min_len: int = 20, max_len: int = 300
                ) -> list[tuple[int, int]]:
    """[start, end) step ranges from one left heel strike to the next (phase 0 of the
    committed reference is the left heel strike, `loco.data.reference`)."""
    strikes = heel_strikes(grf_left, min_gap=min_len)
    return [(int(a), int(b)) for a, b in zip(strikes[:-1], strikes[1:])
            if min_len <= b - a <= max_len]


def normalise_cycle(values: np.ndarray, points: int = 101) -> np.ndarray:
    """Resample `values[T, ...]` of one cycle onto `points` phases 0..100 % (linear)."""
    values = np.asarray(values, float)
    src = np.linspace(0.0, 1.0, len(values))
    grid = np.linspace(0.0, 1.0, points)
    flat = values.reshape(len(values), -1)
    out = np.stack([np.interp(grid, src, c) for c in flat.T], axis=1)
    return out.reshape((points, *values.shape[1:]))
