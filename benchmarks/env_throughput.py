"""Env throughput against the single-core physics limit (issue 4, "TorchRL side and speed").

Prints, in one run on one machine, for one task (default ``walk``):

1. raw ``mj_step`` rate of the body: one MjData, random excitations (uniform in the ctrl
   range, a new draw per control step), reset from the keyframe when the pelvis falls below
   the task's fall height or the episode ends - the same dynamics the envs see; the
   *physics limit* in control steps/s is this rate / substeps per control step;
2. the single gymnasium env (``loco/<Task>-v0``) steps/s with random actions;
3. the batched TorchRL env (`MujocoBatchEnv`, ``step_and_maybe_reset``) frames/s, N = 1, 16,
   64, 256, and at N = 64 with the worlds stepped on ``--threads`` physics threads
   (``env.physics_threads``);
4. a TorchRL `Collector` with a random policy over the batched env at N = 64, one process,
   with one and with ``--threads`` physics threads;
5. a `MultiSyncCollector` with two worker processes, each over a batched env at N = 64,
   next to the raw physics of two concurrent processes (what the cores can give at all).

Bars: (4) with threads, one process: >= 1.5x the single-core limit (two cores' physics);
(2) >= 75 % of it.

    python benchmarks/env_throughput.py [--task walk|stand|walk_planar|amputee_walk] [--seconds 4]
        [--body <name or body YAML>] [--only raw gym batched collector multi] [--threads 2]

``--body`` runs the task on another body (``env.body``, e.g. the MyoLeg YAML of
``python -m loco.assets_build myoleg``); ``--only`` runs some of the measurements (the raw
physics limit always).
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one thread per (worker) process
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from loco.envs.gym_task import load_env_config  # noqa: E402

PARTS = ("raw", "gym", "batched", "collector", "multi")


def _cfg(task_name: str, body: str | None = None, **kw) -> dict:
    return load_env_config(task_name, **({"body": body} if body else {}), **kw)


def raw_physics(task_name: str, seconds: float, body: str | None = None) -> tuple[float, int]:
    """mj_step/s under random excitation with falls reset; returns (rate, substeps)."""
    from loco.envs.mujoco_batch import build_task

    task = build_task(_cfg(task_name, body), n=1)
    m = task.model
    d = mujoco.MjData(m)
    k = int(round(task.control_dt / m.opt.timestep))
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, task.body.keyframe)
    l2m = task.l2m  # the pelvis height's qpos column: a free root's z, else pelvis_ty's
    hq = l2m.free.q + 2 if l2m.free is not None else (
        l2m.height_q if l2m.height_q is not None else l2m.root_q[1])
    fall, length = task.fall_height, task.episode_steps
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    actions = rng.uniform(lo, hi, (4096, m.nu))
    mujoco.mj_resetDataKeyframe(m, d, key)
    t_ep, i = 0, 0
    start = time.perf_counter()
    while True:
        d.ctrl[:] = actions[i & 4095]
        mujoco.mj_step(m, d, k)
        i += 1
        t_ep += 1
        if d.qpos[hq] < fall or t_ep >= length:
            mujoco.mj_resetDataKeyframe(m, d, key)
            t_ep = 0
        if i % 256 == 0 and time.perf_counter() - start > seconds:
            break
    return i * k / (time.perf_counter() - start), k


def raw_physics_two_procs(task_name: str, seconds: float, body: str | None = None) -> float:
    """Sum of `raw_physics` rates of two concurrent processes: what the machine can give."""
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(2) as pool:
        rates = pool.starmap(raw_physics, [(task_name, seconds, body)] * 2)
    return sum(r for r, _ in rates)


def gym_single(task_name: str, seconds: float, body: str | None = None) -> float:
    import gymnasium as gym

    import loco.envs  # noqa: F401

    ids = {"walk": "loco/Walk-v0", "stand": "loco/Stand-v0", "walk_planar": "loco/WalkPlanar-v0",
           "amputee_walk": "loco/AmputeeWalk-v0"}
    env = gym.make(ids[task_name], disable_env_checker=True,
                   **({"body": body} if body else {})).unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    sp = env.action_space
    actions = rng.uniform(sp.low, sp.high, (4096, sp.shape[0])).astype(np.float32)
    i = 0
    start = time.perf_counter()
    while True:
        _, _, term, trunc, _ = env.step(actions[i & 4095])
        i += 1
        if term or trunc:
            env.reset()
        if i % 128 == 0 and time.perf_counter() - start > seconds:
            break
    return i / (time.perf_counter() - start)


def batched(task_name: str, n: int, seconds: float, body: str | None = None,
            threads: int = 1) -> float:
    from loco.envs.mujoco_batch import MujocoBatchEnv, build_task

    env = MujocoBatchEnv(build_task(_cfg(task_name, body, physics_threads=threads), n), seed=0)
    td = env.reset()
    actions = [env.action_spec.rand() for _ in range(64)]
    i = 0
    start = time.perf_counter()
    while True:
        td["action"] = actions[i & 63]
        _, td = env.step_and_maybe_reset(td)
        i += 1
        if i % 16 == 0 and time.perf_counter() - start > seconds:
            break
    rate = i * n / (time.perf_counter() - start)
    env.close()
    return rate


def _env_fn(task_name: str, n: int, body: str | None = None, threads: int = 1):
    from loco.envs.mujoco_batch import make_loco_env

    return make_loco_env(_cfg(task_name, body, num_worlds=n, physics_threads=threads), seed=0)


def collector(task_name: str, n: int, seconds: float, workers: int = 1,
              body: str | None = None, threads: int = 1) -> float:
    from torchrl.collectors import Collector, MultiSyncCollector
    from torchrl.envs.utils import RandomPolicy

    fn = functools.partial(_env_fn, task_name, n, body, threads)
    probe = fn()
    policy = RandomPolicy(probe.action_spec)
    probe.close()
    fpb = n * 64 * workers
    kw = dict(frames_per_batch=fpb, total_frames=-1)
    coll = (Collector(fn, policy, **kw) if workers == 1
            else MultiSyncCollector([fn] * workers, policy, **kw))
    it = iter(coll)
    next(it)  # warm-up (process start, first resets)
    frames, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        frames += next(it).numel()
    rate = frames / (time.perf_counter() - start)
    coll.shutdown()
    return rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", default="walk",
                    choices=["walk", "stand", "walk_planar", "amputee_walk"])
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--body", default=None, help="env.body: a body name or body YAML path")
    ap.add_argument("--only", nargs="+", default=list(PARTS), choices=PARTS,
                    help="the measurements to run (default: all)")
    ap.add_argument("--threads", type=int, default=2,
                    help="env.physics_threads of the threaded rows (default 2)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    s, task, body, only, th = args.seconds, args.task, args.body, set(args.only), args.threads
    print(f"machine: {platform.machine()}, {os.cpu_count()} logical cores, "
          f"{platform.processor() or platform.platform()}; Python {platform.python_version()}; "
          f"MuJoCo {mujoco.__version__}; torch {torch.__version__}")
    mj_rate, k = raw_physics(task, s, body)
    limit = mj_rate / k
    print(f"task {task}, body {body or 'default'}: raw mj_step/s {mj_rate:,.0f}; substeps per "
          f"control step {k}; physics limit {limit:,.0f} control steps/s (single core)")
    two = raw_physics_two_procs(task, s, body) / k if "multi" in only else float("nan")
    if "multi" in only:
        print(f"raw physics, 2 concurrent processes: {two:,.0f} control steps/s "
              f"= {two / limit:.2f}x the single-core limit (this machine's parallel capacity)")
    rows = []

    def row(name: str, rate: float, bar: float | None = None) -> None:
        frac = rate / limit
        ok = "" if bar is None else ("met" if frac >= bar else "NOT met")
        bar_s = "" if bar is None else f">= {bar:.0%}"
        rows.append((name, rate, frac, bar_s, ok))
        print(f"{name:<42} {rate:>10,.0f} /s  {frac:>6.0%} of limit  {bar_s:>7} {ok}", flush=True)

    if "gym" in only:
        row("gymnasium single env (steps/s)", gym_single(task, s, body), 0.75)
    if "batched" in only:
        for n in (1, 16, 64, 256):
            row(f"batched TorchRL env N={n} (frames/s)", batched(task, n, s, body))
        row(f"batched TorchRL env N=64, {th} physics threads", batched(task, 64, s, body, th))
    if "collector" in only:
        row("Collector, random policy, N=64", collector(task, 64, s, body=body))
        row(f"Collector, random policy, N=64, {th} physics threads",
            collector(task, 64, s, body=body, threads=th), 1.5)
    if "multi" in only:
        row("MultiSyncCollector 2 procs x N=64", collector(task, 64, s, workers=2, body=body))
    print("\n| measurement | rate [/s] | fraction of physics limit | bar | |")
    print("|---|---|---|---|---|")
    print(f"| raw mj_step (x1/{k} = limit {limit:,.0f} control steps/s) | {mj_rate:,.0f} | | | |")
    if "multi" in only:
        print(f"| raw physics, 2 processes (control steps/s) | {two:,.0f} | {two / limit:.0%} "
              "| | |")
    for name, rate, frac, bar_s, ok in rows:
        print(f"| {name} | {rate:,.0f} | {frac:.0%} | {bar_s} | {ok} |")


if __name__ == "__main__":
    main()
