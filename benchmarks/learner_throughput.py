"""Learner throughput (issue 11): gradient updates/s of each recipe at its paper batch size,
eager vs `torch.compile`, and the replay overhead of segment-prioritised sampling.

For each recipe the modules and loss are built exactly as `python -m loco.train` builds
them (same config, same env specs); the data is a real random-policy rollout of the task.
One *update* = sample a batch + loss + backward + optimiser step(s) + target update (+ the
segment-priority write for `sac_vec`); the parts are timed separately so the sampling share
is visible. `sac_vec` samples from a segment-PER buffer holding 250,000 transitions.

    python benchmarks/learner_throughput.py [--quick] [--compile] [--recipes sac sac_vec ...]

Writes `benchmarks/results/learner_throughput.md` (or prints only, with --no-write).
Bar (issue 11): sampling + priority update <= 25 % of an update's time.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("RL_WARNINGS", "0")
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "learner_throughput.md"


@dataclass
class Learner:
    """What one recipe's update needs: a sampler, the update step and an optional post-step."""

    name: str
    batch: str
    sample: Callable[[], object]
    step: Callable[[object], object]
    after: Callable[[object], None] | None = None
    notes: list[str] = field(default_factory=list)


def _cfg(*overrides: str):
    from hydra import compose, initialize_config_dir

    from loco.loop.config import register_resolvers
    from loco.paths import conf_dir

    register_resolvers()
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=["progress=false", *overrides])


def _env_and_rollout(cfg, worlds: int, steps: int):
    from loco.loop.run import Run

    run = Run.open(cfg, Path(tempfile.mkdtemp(prefix="loco_bench_")) / "run")
    env = run.make_env()
    torch.manual_seed(0)
    rollout = env.rollout(steps, break_when_any_done=False)  # random actions, [N, T]
    return run, env, rollout


def _sgd(params_opts, loss_td):
    from loco.algos.common import loss_terms

    for opt in params_opts:
        opt.zero_grad(set_to_none=True)
    sum(loss_terms(loss_td).values()).backward()
    for opt in params_opts:
        opt.step()
    return loss_td


def sac() -> Learner:
    from loco.algos import sac
    from loco.buffers import make_buffer

    cfg = _cfg("+algo=sac", "env=walk", "env.num_worlds=16")
    run, env, ro = _env_and_rollout(cfg, 16, 128)
    modules = sac.build(cfg, env)
    loss = sac.make_loss(cfg, modules, env)
    optims = list(sac.make_optimisers(cfg, loss).values())
    from torchrl.objectives import SoftUpdate

    target = SoftUpdate(loss, tau=0.005)
    buf = make_buffer(cfg.buffer, torch.device("cpu"))
    buf.extend(ro.reshape(-1))

    def step(td):
        out = _sgd(optims, loss(td))
        target.step()
        return out

    return Learner("sac (walk, MLP 2x256)", f"{buf.batch_size} transitions", buf.sample, step)


def sac_vec(fill: int = 250_000) -> Learner:
    from torchrl.objectives import SoftUpdate

    from loco.algos import sac_vec
    from loco.buffers import make_buffer

    cfg = _cfg("+algo=sac_vec", "env=walk_imu", "env.num_worlds=32", "buffer=segment_per")
    run, env, ro = _env_and_rollout(cfg, 32, 200)
    modules = sac_vec.build(cfg, env)
    loss = sac_vec.make_loss(cfg, modules, env)
    names, _, _ = sac_vec.reward_terms(env)
    a = cfg.algo
    optims = [torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), a.lr_actor),
              torch.optim.Adam(loss.qvalue_network_params.flatten_keys().values(), a.lr_critic),
              torch.optim.Adam([loss.log_alpha], a.lr_alpha)]
    target = SoftUpdate(loss, tau=float(a.tau))
    buf = make_buffer(cfg.buffer, torch.device("cpu"))
    while len(buf) * int(cfg.buffer.segment_length - cfg.buffer.overlap) < fill:
        buf.extend(ro.clone())
        buf.segmenter.reset()
    stored = len(buf) * int(cfg.buffer.segment_length - cfg.buffer.overlap)

    def sample():
        buf.anneal(1000)
        return buf.sample()

    def step(td):
        out = _sgd(optims, loss(td))
        target.step()
        return out

    return Learner(
        f"sac_vec (walk_imu, {len(names)} terms + entropy head, residual 4x256 LN)",
        f"{buf.batch_size} segments x {cfg.buffer.segment_length} steps", sample, step,
        after=buf.update_segment_priority,
        notes=[f"segment-PER buffer: {len(buf)} segments (~{stored:,} transitions)"])


def ddpg_coord() -> Learner:
    from tensordict.nn import TensorDictModule  # noqa: F401
    from torchrl.objectives import DDPGLoss, SoftUpdate, ValueEstimators

    from loco.algos import ddpg_coord
    from loco.buffers import make_buffer

    cfg = _cfg("+algo=ddpg_coord", "algo.n_policies=3", "env.num_worlds=16")
    run, env, ro = _env_and_rollout(cfg, 16, 128)
    modules = ddpg_coord.build(cfg, env, stage=0)
    a = cfg.algo
    loss = DDPGLoss(modules["actor"], modules["critic"], loss_function=a.loss_function,
                    delay_actor=True, delay_value=True)
    loss.make_value_estimator(ValueEstimators.TD0, gamma=float(a.gamma))
    optims = [torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), a.lr_actor),
              torch.optim.Adam(loss.value_network_params.flatten_keys().values(), a.lr_critic)]
    target = SoftUpdate(loss, tau=float(a.tau))
    buf = make_buffer(cfg.buffer, torch.device("cpu"))
    buf.extend(ro.reshape(-1))
    k = len(modules["actor"].module.units)

    def step(td):
        out = _sgd(optims, loss(td))
        target.step()
        return out

    return Learner(f"ddpg_coord (stand, K={k} policies + coordinator)",
                   f"{buf.batch_size} transitions", buf.sample, step)


def ppo() -> Learner:
    from loco.algos import ppo, ppo_imitation

    cfg = _cfg("+algo=ppo_imitation", "env.num_worlds=16")
    run, env, ro = _env_and_rollout(cfg, 16, 128)
    modules = ppo_imitation.build(cfg, env)
    loss = ppo.make_loss(cfg, modules)
    opt = torch.optim.Adam(loss.parameters(), lr=float(cfg.algo.lr))
    # the collector records the behaviour log-prob; here: the current policy's
    with torch.no_grad():
        modules["actor"](ro)
        loss.value_estimator(ro)
    flat = ro.reshape(-1)
    mb = int(cfg.algo.minibatch_size)
    params = list(loss.parameters())

    def sample():
        return flat[torch.randint(flat.shape[0], (mb,))]

    def step(td):
        out = loss(td)
        from loco.algos.common import loss_terms

        opt.zero_grad(set_to_none=True)
        sum(loss_terms(out).values()).backward()
        torch.nn.utils.clip_grad_norm_(params, float(cfg.algo.max_grad_norm))
        opt.step()
        return out

    return Learner(f"ppo_imitation (amputee, 2x312 tanh, {cfg.algo.action_dist})",
                   f"{mb} transitions (minibatch)", sample, step)


RECIPES = {"sac": sac, "sac_vec": sac_vec, "ddpg_coord": ddpg_coord, "ppo": ppo}


def time_learner(lr: Learner, seconds: float, compiled: bool = False) -> dict[str, float]:
    """Mean seconds of sample / step / after, over as many updates as fit in `seconds`."""
    step = lr.step
    if compiled:
        step = torch.compile(lr.step)
    t_compile = time.perf_counter()
    for _ in range(3):  # warm-up (and compilation)
        td = lr.sample()
        step(td)
        if lr.after:
            lr.after(td)
    t_compile = time.perf_counter() - t_compile
    ts, tu, ta, n = 0.0, 0.0, 0.0, 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds or n < 5:
        t0 = time.perf_counter()
        td = lr.sample()
        t1 = time.perf_counter()
        step(td)
        t2 = time.perf_counter()
        if lr.after:
            lr.after(td)
        t3 = time.perf_counter()
        ts, tu, ta, n = ts + t1 - t0, tu + t2 - t1, ta + t3 - t2, n + 1
    return {"sample": ts / n, "update": tu / n, "after": ta / n, "n": n,
            "warmup": t_compile}


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 s per measurement")
    ap.add_argument("--compile", action="store_true", help="also time torch.compile(update)")
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--recipes", nargs="*", default=list(RECIPES))
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--out", type=Path, default=OUT, help="results file (Markdown)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    seconds = 2.0 if args.quick else args.seconds
    rows = []
    for name in args.recipes:
        lr = RECIPES[name]()
        modes = [False] + ([True] if args.compile else [])
        for compiled in modes:
            try:
                t = time_learner(lr, seconds, compiled)
            except Exception as err:  # a compile failure is a result, not a crash
                rows.append({"recipe": lr.name, "mode": "compile", "error": repr(err)[:200]})
                print(f"{lr.name:<60} compile FAILED: {err!r}"[:300], flush=True)
                continue
            total = t["sample"] + t["update"] + t["after"]
            row = {"recipe": lr.name, "batch": lr.batch,
                   "mode": "compile" if compiled else "eager",
                   "updates_per_s": 1.0 / total, "sample_ms": 1e3 * t["sample"],
                   "update_ms": 1e3 * t["update"], "priority_ms": 1e3 * t["after"],
                   "replay_share": (t["sample"] + t["after"]) / total, "n": t["n"],
                   "warmup_s": t["warmup"], "notes": "; ".join(lr.notes)}
            rows.append(row)
            print(f"{lr.name:<60} {row['mode']:<8} {row['updates_per_s']:7.1f} upd/s  "
                  f"sample {row['sample_ms']:.2f} ms  update {row['update_ms']:.2f} ms  "
                  f"priority {row['priority_ms']:.2f} ms  replay share "
                  f"{row['replay_share']:.0%}", flush=True)
    if not args.no_write:
        write(rows, seconds, args)
    return rows


def table_row(r: dict) -> str:
    """One Markdown row of the learner table (a failed compile keeps its error)."""
    if "error" in r:
        return f"| {r['recipe']} | | {r['mode']} | failed | | | | | {r['error']} |"
    return (f"| {r['recipe']} | {r['batch']} | {r['mode']} | {r['updates_per_s']:.1f} "
            f"| {r['sample_ms']:.2f} | {r['update_ms']:.2f} | {r['priority_ms']:.2f} "
            f"| {r['replay_share']:.0%} | {r['notes']} |")


def write(rows: list[dict], seconds: float, args) -> None:
    import mujoco
    import torchrl

    lines = [
        "# Learner throughput (`python benchmarks/learner_throughput.py"
        + (" --quick" if args.quick else "") + (" --compile" if args.compile else "") + "`)",
        "",
        f"- machine: {platform.machine()}, {os.cpu_count()} logical cores, "
        f"{platform.platform()}; Python {platform.python_version()}; torch {torch.__version__}"
        f"; torchrl {torchrl.__version__}; MuJoCo {mujoco.__version__}; 1 torch thread; CPU",
        f"- {seconds:.0f} s per measurement after 3 warm-up updates; command line: "
        f"`{' '.join(sys.argv)}`",
        "- update = sample + loss + backward + optimiser step + target update (+ priority "
        "write); replay share = (sample + priority write) / update; bar <= 25 %",
        "",
        "| recipe | batch | mode | updates/s | sample ms | loss+step ms | priority ms "
        "| replay share | notes |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [table_row(r) for r in rows]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
