"""Learner throughput (issue 11): gradient updates/s of each recipe at its paper batch size,
eager vs `torch.compile`, and the replay overhead of segment-prioritised sampling.

For each recipe the modules and loss are built exactly as `python -m loco.train` builds
them (same config, same env specs); the data is a real random-policy rollout of the task.
One *update* = sample a batch + loss + backward + optimiser step(s) + target update (+ the
segment-priority write for `sac_vec`); the parts are timed separately so the sampling share
is visible. `sac_vec` samples from a segment-PER buffer holding 250,000 transitions.

    python benchmarks/learner_throughput.py [--quick] [--compile] [--threads 1 2]
        [--recipes sac sac_vec ...]

Each update's matmul FLOPs are counted (`torch.utils.flop_counter.FlopCounterMode` over
real updates: mm, addmm, bmm and their backward), so GFLOP/s is counted work over wall time,
set against the machine's float32 matmul peak measured in the same run at the same thread
count (``--threads``: 1 and all cores by default).

Writes `benchmarks/results/learner_throughput.md` (or prints only, with --no-write).
Bars: sampling + priority update <= 25 % of an update's time (issue 11); learner >= 60 %
of the matmul peak on all cores (issue 45).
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
    optims = list(sac_vec.make_optimisers(cfg, loss).values())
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
    """The Stand recipe as `+experiment=stand_paper004` trains it (TD3 twins, 5-step
    targets, the actor every 2nd update), at its widest stage (K=3 policies)."""
    from torchrl.objectives import SoftUpdate

    from loco.algos import ddpg_coord
    from loco.algos.common import action_spec, adam
    from loco.algos.ddpg import actor_due, critic_params, make_loss, update
    from loco.buffers import make_buffer

    cfg = _cfg("+experiment=stand_paper004", "env.num_worlds=16")
    run, env, ro = _env_and_rollout(cfg, 16, 128)
    stage = len(cfg.algo.stages) - 1
    modules = ddpg_coord.build(cfg, env, stage=stage)
    a = cfg.algo
    loss = make_loss(cfg, {"actor": modules["actor"], "qvalue": modules["critic"]},
                     action_spec(env))
    optims = {"actor": adam(modules["actor"].parameters(), a.lr_actor),
              "critic": adam(critic_params(loss), a.lr_critic)}
    target = SoftUpdate(loss, tau=float(a.tau))
    buf = make_buffer(cfg.buffer, torch.device("cpu"))
    buf.extend(ro.reshape(-1))
    k = len(modules["actor"].module.units)
    count = [0]

    def step(td):
        due = actor_due(a, count[0])
        count[0] += 1
        out = update(loss, td, optims, run, critic_only=not due)
        if due:
            target.step()
        return out

    return Learner(f"ddpg_coord (stand TD3, K={k} policies + coordinator)",
                   f"{buf.batch_size} transitions", buf.sample, step,
                   notes=["actor every 2nd update"])


def ppo() -> Learner:
    from loco.algos import ppo, ppo_imitation
    from loco.algos.common import adam

    cfg = _cfg("+algo=ppo_imitation", "env.num_worlds=16")
    run, env, ro = _env_and_rollout(cfg, 16, 128)
    modules = ppo_imitation.build(cfg, env)
    loss = ppo.make_loss(cfg, modules)
    opt = adam(loss.parameters(), cfg.algo.lr)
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


def matmul_peak(seconds: float = 2.0, n: int = 1024) -> float:
    """float32 GFLOP/s of an n x n matmul at the current thread count (the best of 3)."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    best = 0.0
    for _ in range(3):
        a @ b
        start, k = time.perf_counter(), 0
        while time.perf_counter() - start < seconds / 3 or k < 3:
            a @ b
            k += 1
        best = max(best, 2 * n ** 3 * k / (time.perf_counter() - start) / 1e9)
    return best


def flops_per_update(lr: Learner, updates: int = 4) -> float:
    """Matmul FLOPs of one update (mean over ``updates`` real ones), counted with PyTorch's
    FLOP formulas (`torch.utils.flop_counter.flop_registry`: mm, addmm, bmm, convolutions,
    attention, forward and backward) on every op dispatched. (FlopCounterMode itself also
    tracks modules, which trips over TensorDict parameters.)"""
    from torch.utils._python_dispatch import TorchDispatchMode
    from torch.utils.flop_counter import flop_registry

    class Count(TorchDispatchMode):
        total = 0

        def __torch_dispatch__(self, func, types, args=(), kwargs=None):
            kwargs = kwargs or {}
            out = func(*args, **kwargs)
            formula = flop_registry.get(func._overloadpacket)
            if formula is not None:
                Count.total += formula(*args, **kwargs, out_val=out)
            return out

    with Count():
        for _ in range(updates):
            td = lr.sample()
            lr.step(td)
            if lr.after:
                lr.after(td)
    return Count.total / updates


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
    ap.add_argument("--threads", nargs="*", type=int, default=sorted({1, os.cpu_count() or 1}),
                    help="torch thread counts to measure at")
    args = ap.parse_args(argv)
    seconds = 2.0 if args.quick else args.seconds
    rows = []
    peaks = {}
    for threads in args.threads:
        torch.set_num_threads(threads)
        peaks[threads] = matmul_peak()
        print(f"matmul peak at {threads} thread(s): {peaks[threads]:.1f} GFLOP/s", flush=True)
    torch.set_num_threads(1)
    for name in args.recipes:
        lr = RECIPES[name]()
        flops = flops_per_update(lr)
        modes = [(th, False) for th in args.threads] + (
            [(args.threads[0], True)] if args.compile else [])
        for threads, compiled in modes:
            torch.set_num_threads(threads)
            try:
                t = time_learner(lr, seconds, compiled)
            except Exception as err:  # a compile failure is a result, not a crash
                rows.append({"recipe": lr.name, "mode": "compile", "error": repr(err)[:200]})
                print(f"{lr.name:<60} compile FAILED: {err!r}"[:300], flush=True)
                continue
            total = t["sample"] + t["update"] + t["after"]
            gflops = flops / total / 1e9
            row = {"recipe": lr.name, "batch": lr.batch, "threads": threads,
                   "gflop_per_update": flops / 1e9, "gflops": gflops,
                   "peak_share": gflops / peaks[threads],
                   "mode": "compile" if compiled else "eager",
                   "updates_per_s": 1.0 / total, "sample_ms": 1e3 * t["sample"],
                   "update_ms": 1e3 * t["update"], "priority_ms": 1e3 * t["after"],
                   "replay_share": (t["sample"] + t["after"]) / total, "n": t["n"],
                   "warmup_s": t["warmup"], "notes": "; ".join(lr.notes)}
            rows.append(row)
            print(f"{lr.name:<60} {row['mode']:<8} {threads} thr {row['updates_per_s']:7.1f} "
                  f"upd/s  {gflops:.1f} GFLOP/s ({row['peak_share']:.0%} of peak)  "
                  f"sample {row['sample_ms']:.2f} ms  update {row['update_ms']:.2f} ms  "
                  f"priority {row['priority_ms']:.2f} ms  replay share "
                  f"{row['replay_share']:.0%}", flush=True)
    torch.set_num_threads(1)
    if not args.no_write:
        write(rows, seconds, args, peaks)
    return rows


def table_row(r: dict) -> str:
    """One Markdown row of the learner table (a failed compile keeps its error)."""
    if "error" in r:
        return f"| {r['recipe']} | | {r['mode']} | | failed | | | | | | | | {r['error']} |"
    return (f"| {r['recipe']} | {r['batch']} | {r['mode']} | {r['threads']} "
            f"| {r['updates_per_s']:.1f} | {r['gflop_per_update']:.3f} | {r['gflops']:.1f} "
            f"| {r['peak_share']:.0%} | {r['sample_ms']:.2f} | {r['update_ms']:.2f} "
            f"| {r['priority_ms']:.2f} | {r['replay_share']:.0%} | {r['notes']} |")


def write(rows: list[dict], seconds: float, args, peaks: dict[int, float]) -> None:
    import mujoco
    import torchrl

    from loco.machine import cpu_name

    lines = [
        "# Learner throughput (`python benchmarks/learner_throughput.py"
        + (" --quick" if args.quick else "") + (" --compile" if args.compile else "") + "`)",
        "",
        f"- machine: {platform.machine()} ({cpu_name()}), {os.cpu_count()} logical cores, "
        f"{platform.platform()}; Python {platform.python_version()}; torch {torch.__version__}"
        f"; torchrl {torchrl.__version__}; MuJoCo {mujoco.__version__}; CPU",
        "- float32 matmul peak (1024 x 1024, best of 3): " + ", ".join(
            f"{th} thread(s) {p:.1f} GFLOP/s" for th, p in peaks.items()),
        f"- {seconds:.0f} s per measurement after 3 warm-up updates; command line: "
        f"`{' '.join(sys.argv)}`",
        "- update = sample + loss + backward + optimiser step + target update (+ priority "
        "write); replay share = (sample + priority write) / update; bar <= 25 %",
        "",
        "| recipe | batch | mode | threads | updates/s | GFLOP/update | GFLOP/s | of peak "
        "| sample ms | loss+step ms | priority ms | replay share | notes |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [table_row(r) for r in rows]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
