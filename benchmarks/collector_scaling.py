"""Collection throughput: sync vs multi-process vs Ray (issue 10).

The three collectors `loco.loop.collectors.make_collector` builds (`collector=sync`,
`collector=multi`, `collector=ray`) collect the same total frames on the same task with
uniform random actions (the collectors' own `init_random_frames` path, so the policy is never
called), each over batched worlds (`env.num_worlds`). Reported: frames/s over the whole
collection (startup excluded: workers are built and the first batch is collected before the
clock starts) and the startup time (construction to first batch). Each learner batch is
`frames_per_batch` frames; multi and ray split it over their workers.

    python benchmarks/collector_scaling.py [--task stand] [--worlds 8] [--workers 2]
        [--frames 16000] [--out benchmarks/results/collector_scaling.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("RL_WARNINGS", "0")

import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402

from loco.algos import sac_vec  # noqa: E402
from loco.loop.collectors import make_collector  # noqa: E402
from loco.loop.config import register_resolvers  # noqa: E402
from loco.loop.run import Run  # noqa: E402
from loco.paths import conf_dir  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "collector_scaling.md"


def _cfg(task: str, worlds: int, collector: str, workers: int, frames: int, fpb: int):
    register_resolvers()
    overrides = [
        "+algo=sac_vec", f"env={task}", f"env.num_worlds={worlds}", f"collector={collector}",
        f"collector.num_workers={workers}", f"total_frames={frames + fpb}",
        f"frames_per_batch={fpb}", f"collector.init_random_frames={frames + fpb}",
        "algo.actor.hidden=32", "algo.actor.depth=2", "algo.critic.hidden=32",
        "algo.critic.depth=2", "device=cpu",
    ]
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=overrides)


def measure(task: str, worlds: int, collector: str, workers: int, frames: int,
            fpb: int) -> dict[str, float | str]:
    """Startup seconds and steady frames/s of one collector (see module docstring)."""
    cfg = _cfg(task, worlds, collector, workers, frames, fpb)
    run = Run(cfg=cfg, dir=None, device=torch.device("cpu"))
    env = run.env_fn()()
    actor = sac_vec.build(cfg, env)["actor"]
    env.close()
    t0 = time.perf_counter()
    coll = make_collector(cfg, run.env_fn(), actor, 0, torch.device("cpu"),
                          int(cfg.collector.init_random_frames))
    it = iter(coll)
    next(it)  # workers up, first batch in
    t1 = time.perf_counter()
    got = 0
    for batch in it:
        got += batch.numel()
    t2 = time.perf_counter()
    coll.shutdown()
    return {"collector": collector, "workers": workers if collector != "sync" else 1,
            "worlds": worlds, "frames": got, "startup_s": t1 - t0, "fps": got / (t2 - t1)}


def versions() -> str:
    import mujoco
    import torchrl

    try:
        import ray

        ray_v = ray.__version__
    except ImportError:
        ray_v = "not installed"
    return (f"Python {platform.python_version()}, torch {torch.__version__}, torchrl "
            f"{torchrl.__version__}, mujoco {mujoco.__version__}, ray {ray_v}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="stand")
    ap.add_argument("--worlds", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--frames", type=int, default=16000)
    ap.add_argument("--frames-per-batch", type=int, default=800)
    ap.add_argument("--note", default="", help="a line about the machine's load")
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args()
    rows, load_before = [], os.getloadavg()
    for name in ("sync", "multi", "ray"):
        row = measure(a.task, a.worlds, name, a.workers, a.frames, a.frames_per_batch)
        print(row, flush=True)
        rows.append(row)
    base = rows[0]["fps"]
    lines = [
        "# Collection throughput: sync vs multi-process vs Ray",
        "",
        f"`python benchmarks/collector_scaling.py --task {a.task} --worlds {a.worlds} "
        f"--workers {a.workers} --frames {a.frames} --frames-per-batch {a.frames_per_batch}`",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPU cores visible, "
        f"{platform.platform()}. {versions()}.",
        "",
        "Uniform random actions (the collectors' `init_random_frames` path), "
        f"env `{a.task}` with {a.worlds} batched worlds per env, the same "
        f"{a.frames} frames per collector after the first batch; startup (workers built, "
        "first batch in) is timed apart. multi: TorchRL `MultiSyncCollector`; ray: "
        "TorchRL `RayCollector` on a private single-node Ray cluster (`collector=ray`).",
        "",
        "| collector | processes collecting | worlds each | frames | startup s | frames/s "
        "| vs sync |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['collector']} | {r['workers']} | {r['worlds']} | {r['frames']} | "
                     f"{r['startup_s']:.1f} | {r['fps']:.0f} | {r['fps'] / base:.2f}x |")
    load_after = os.getloadavg()
    lines += ["", f"Load average (1/5/15 min) before: {load_before[0]:.2f} / {load_before[1]:.2f}"
              f" / {load_before[2]:.2f}; after: {load_after[0]:.2f} / {load_after[1]:.2f} / "
              f"{load_after[2]:.2f} (on {os.cpu_count()} cores)."]
    if a.note:
        lines += ["", a.note]
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
