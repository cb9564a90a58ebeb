"""What the collector bar of issues 4 and 11 leaves for everything that is not physics.

For each task, in one run: the physics limit (raw single-`MjData` `mj_step` rate / substeps,
as `env_throughput.py`), the time per N=64 batch step that 85 % of it allows, the time the
Python loop of `mj_step` over 64 worlds takes alone, and the *TorchRL floor*: a TorchRL
`Collector` with a random policy over a `MujocoBatchEnv` whose step does no physics and no
task work (it returns a cached next tensordict, with one world reset every third step as a
random policy's falls do), so what remains is TorchRL's collector loop, the policy call,
`step_mdp`, the env's own write of the reset worlds into the root and the batch stacking.
If the floor plus the physics exceeds the 85 % budget, no task code, however fast, meets
the bar at N=64.

    python benchmarks/collector_floor.py [--tasks walk stand amputee_walk] [--seconds 3]

Writes `benchmarks/results/collector_floor.md`.
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("RL_WARNINGS", "0")
import numpy as np  # noqa: E402
import torch  # noqa: E402
from env_throughput import raw_physics  # noqa: E402
from torchrl.collectors import Collector  # noqa: E402
from torchrl.envs.utils import RandomPolicy  # noqa: E402

from loco.envs.gym_task import load_env_config  # noqa: E402
from loco.envs.mujoco_batch import MujocoBatchEnv, build_task  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
N = 64
_CACHE: dict = {}


class NoWorkEnv(MujocoBatchEnv):
    """The real env's specs and one-pass step, minus physics and task work."""

    def _advance(self, action: torch.Tensor):
        key = id(self)
        if key not in _CACHE:
            _CACHE[key] = [super()._advance(action)[0], 0]
        _CACHE[key][1] += 1
        k = _CACHE[key][1]
        done = np.zeros(self.n_worlds, bool)
        if k % 3 == 0:
            done[k % self.n_worlds] = True
        nxt = _CACHE[key][0].copy()
        d = torch.from_numpy(done)[:, None]
        nxt.update({"done": d, "terminated": d.clone(), "truncated": torch.zeros_like(d)})
        return nxt, done

    def _reset_worlds(self, idx: np.ndarray) -> torch.Tensor:
        return torch.zeros(self.n_worlds, self._obs_dim)


def torchrl_floor(task: str, seconds: float) -> float:
    """Seconds per N=64 batch step of the collector over `NoWorkEnv`."""
    fn = functools.partial(NoWorkEnv, build_task(load_env_config(task, num_worlds=N)), 0)
    coll = Collector(fn, RandomPolicy(fn().action_spec), frames_per_batch=N * 64,
                     total_frames=-1)
    it = iter(coll)
    next(it)
    frames, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        frames += next(it).numel()
    dt = (time.perf_counter() - start) / (frames / N)
    coll.shutdown()
    return dt


def physics_loop(task: str, seconds: float) -> float:
    """Seconds per control step of the plain Python loop of `mj_step` over 64 worlds
    (random excitations; a world that fell or reached the episode length restarts from the
    keyframe, as in `env_throughput.raw_physics`), nothing gathered."""
    import mujoco

    t = build_task(load_env_config(task), n=1)
    m, k = t.model, int(round(t.control_dt / t.model.opt.timestep))
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, t.body.keyframe)
    hq = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "pelvis_ty")]
    datas = [mujoco.MjData(m) for _ in range(N)]
    for d in datas:
        mujoco.mj_resetDataKeyframe(m, d, key)
    t_ep = np.zeros(N, int)
    rng = np.random.default_rng(0)
    ctrl = rng.uniform(m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1], (64, N, m.nu))
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        c = ctrl[steps & 63]
        for i, d in enumerate(datas):
            d.ctrl[:] = c[i]
            mujoco.mj_step(m, d, k)
            t_ep[i] += 1
            if d.qpos[hq] < t.fall_height or t_ep[i] >= t.episode_steps:
                mujoco.mj_resetDataKeyframe(m, d, key)
                t_ep[i] = 0
        steps += 1
    return (time.perf_counter() - start) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", nargs="*", default=["walk", "stand", "amputee_walk"])
    ap.add_argument("--seconds", type=float, default=1.0, help="per measurement")
    ap.add_argument("--rounds", type=int, default=5,
                    help="rounds of (limit, loop, floor) back to back; medians are reported "
                    "(this machine's speed drifts by up to +-20 % over minutes)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    lines = ["# The collector bar's budget against TorchRL's floor (`python "
             "benchmarks/collector_floor.py`)", "",
             f"- machine: {platform.machine()}, {os.cpu_count()} logical cores; Python "
             f"{platform.python_version()}; torch {torch.__version__}; 1 thread; "
             f"{args.rounds} rounds of (physics limit, mj_step loop, TorchRL floor), "
             f"{args.seconds} s each, medians over rounds; the ratio is taken per round", "",
             "| task | physics limit (control steps/s) | 85 % budget per N=64 step ms | "
             "mj_step loop alone ms | left for all else ms | TorchRL floor ms | "
             "(floor + loop) / budget, median (min-max) |", "|---|---|---|---|---|---|---|"]
    for task in args.tasks:
        rows = []
        for _ in range(args.rounds):
            mj, k = raw_physics(task, args.seconds)
            limit = mj / k
            budget = N / (0.85 * limit) * 1e3
            loop = physics_loop(task, args.seconds) * 1e3
            floor = torchrl_floor(task, args.seconds) * 1e3
            rows.append((limit, budget, loop, floor, (floor + loop) / budget))
        med = np.median(np.array(rows), axis=0)
        ratios = [r[-1] for r in rows]
        lines.append(f"| {task} | {med[0]:,.0f} | {med[1]:.2f} | {med[2]:.2f} | "
                     f"{med[1] - med[2]:.2f} | {med[3]:.2f} | {med[4]:.0%} "
                     f"({min(ratios):.0%}-{max(ratios):.0%}) |")
        print(lines[-1], flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "collector_floor.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
