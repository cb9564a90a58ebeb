"""`collector=ray`: TorchRL's RayCollector on a private local Ray cluster with 2 workers.

A killed worker stops the run with RayWorkerLostError (workers are not replaced: the
default weight scheme's torch.distributed group has fixed ranks); the run then resumes
from its last checkpoint with fresh workers and no lost or duplicated metrics rows.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import torch
from conftest import FAST, ROOT, loco_cli, make_cfg, train_in_process, zeroed_ddpg_actor

TINY_SAC_VEC = [
    "+algo=sac_vec", "progress=false", "collector=ray", "collector.num_workers=2",
    "algo.actor.hidden=32", "algo.critic.hidden=32", "algo.actor.depth=2",
    "algo.critic.depth=2", "eval_episodes=1",
]


@pytest.fixture(autouse=True, scope="module")
def _stop_ray_after_module():
    """In-process tests share one local cluster (loco.loop.ray_collector.connect starts it
    once); stop it afterwards so the rest of the suite runs without Ray's processes."""
    yield
    ray = sys.modules.get("ray")
    if ray is not None and ray.is_initialized():
        ray.shutdown()


def test_missing_ray_names_the_install_command(monkeypatch):
    from loco.loop import ray_collector

    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(ImportError, match=r'pip install -e "\.\[ray\]"'):
        ray_collector.import_ray()


def test_local_cluster_is_private_and_small():
    from loco.loop.ray_collector import ray_init_kwargs

    cfg = make_cfg("+algo=sac_vec", "collector=ray", "collector.num_workers=3")
    kw = ray_init_kwargs(cfg.collector)
    assert kw["address"] == "local"  # a new private cluster, never a running one
    assert kw["num_cpus"] == 3 and kw["include_dashboard"] is False
    assert kw["object_store_memory"] == 200 * 1024**2
    joined = ray_init_kwargs(make_cfg("+algo=sac", "collector=ray",
                                      "collector.address=10.0.0.1:6379").collector)
    assert joined["address"] == "10.0.0.1:6379" and "num_cpus" not in joined


def test_frames_per_batch_must_split_over_workers():
    from loco.loop.collectors import make_collector
    from loco.loop.run import Run

    cfg = make_cfg(*TINY_SAC_VEC, "frames_per_batch=101", "total_frames=202")
    run = Run(cfg=cfg, dir=None, device=torch.device("cpu"))
    with pytest.raises(ValueError, match="multiple of collector.num_workers=2"):
        make_collector(cfg, run.env_fn(), torch.nn.Linear(1, 1), 0, torch.device("cpu"))


@pytest.mark.slow  # starts a local Ray cluster (~16 s)
def test_ray_workers_get_new_weights_and_batches_are_per_world_rows():
    """Two actors in two processes; a batch is [workers * worlds, T]; after
    update_policy_weights_() the workers act with the learner's new weights."""
    pytest.importorskip("ray")
    from loco.loop.collectors import make_collector
    from loco.loop.ray_collector import ray_worker_pids

    cfg = make_cfg("+algo=ddpg", *FAST, "collector=ray", "collector.num_workers=2",
                   "frames_per_batch=40", "total_frames=200", "collector.init_random_frames=0")
    run, actor, high = zeroed_ddpg_actor(cfg)
    collector = make_collector(cfg, run.env_fn(), actor, 0, torch.device("cpu"))
    try:
        pids = ray_worker_pids(collector)
        assert len(set(pids)) == 2 and os.getpid() not in pids
        # samplers run at the learner's priority (Ray's default nice 15 starves them)
        mine = os.getpriority(os.PRIO_PROCESS, 0)
        assert [os.getpriority(os.PRIO_PROCESS, p) for p in pids] == [mine, mine]
        it = iter(collector)
        batch = next(it)
        assert batch.shape == (2, 20)
        assert torch.allclose(batch["action"], torch.zeros(1))
        with torch.no_grad():
            actor.module[0].module[-1].bias.fill_(10.0)  # tanh(10) ~ 1: the action bound
        collector.update_policy_weights_()
        batch = next(it)  # sync mode: no batch is in flight between two next() calls
        assert torch.allclose(batch["action"], torch.full((1,), high), atol=1e-3)
    finally:
        collector.shutdown()


@pytest.mark.slow
def test_sac_vec_trains_on_two_ray_workers_with_batched_worlds(tmp_run):
    """End to end: walk with 2 worlds per worker, segment-prioritised replay."""
    pytest.importorskip("ray")
    cfg = make_cfg(*TINY_SAC_VEC, "env=walk", "env.num_worlds=2", "frames_per_batch=80",
                   "total_frames=320", "collector.init_random_frames=80",
                   "buffer.batch_size=4", "eval_every=320", "checkpoint_every=160")
    run = train_in_process(cfg, tmp_run)
    metrics = pd.read_csv(tmp_run / "metrics.csv")
    assert metrics.frames.tolist() == [80, 160, 240, 320]
    learning = metrics.loss_qvalue.notna()
    assert learning.sum() >= 3  # the first batch may not hold batch_size segments yet
    assert run.frames == 320 and run.updates == 8 * learning.sum()  # 0.1 x 80 per batch
    assert len(run.buffer) > 0
    assert torch.load(tmp_run / "checkpoints" / "last.pt", weights_only=True)["frames"] == 320
    assert pd.read_csv(tmp_run / "eval.csv").frames.tolist() == [320]


def _ray_workers_of(pid: int) -> list[int]:
    import psutil

    out = []
    for child in psutil.Process(pid).children(recursive=True):
        try:
            if " ".join(child.cmdline()).startswith("ray::Collector"):
                out.append(child.pid)
        except psutil.Error:
            pass
    return out


@pytest.mark.slow
def test_killed_worker_stops_run_then_resume_completes(tmp_path):
    """SIGKILL one Ray worker mid-run: the run fails naming the resume command; resuming
    (to a total the run had not reached) gives every metrics row exactly once. The run's
    own total is out of reach, so a slow start under load cannot end it before the kill."""
    pytest.importorskip("ray")
    run_dir = tmp_path / "run"
    args = [*TINY_SAC_VEC, "env=gym", "buffer=plain", "buffer.batch_size=32",
            "frames_per_batch=100", "total_frames=1000000", "collector.init_random_frames=100",
            "checkpoint_every=300", "eval_every=0"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "loco.train", *args, f"hydra.run.dir={run_dir}"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONWARNINGS": "ignore", "RL_WARNINGS": "0"},
    )
    last = run_dir / "checkpoints" / "last.pt"
    deadline = time.time() + 400  # Ray's start under load
    try:
        while time.time() < deadline and proc.poll() is None:
            if last.is_file() and torch.load(last, weights_only=True)["frames"] >= 300:
                break
            time.sleep(0.2)
        assert proc.poll() is None, f"run ended before the kill: {proc.stderr.read()[-3000:]}"
        workers = _ray_workers_of(proc.pid)
        assert len(workers) == 2, workers
        os.kill(workers[0], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0, "the run went on without its worker"
    assert "RayWorkerLostError" in stderr and f"resume={run_dir}" in stderr, stderr[-3000:]
    killed_at = torch.load(last, weights_only=True)["frames"]
    assert killed_at >= 300
    total = killed_at + 500

    done = loco_cli("loco.train", f"resume={run_dir}", f"total_frames={total}",
                    "progress=false", timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    metrics = pd.read_csv(run_dir / "metrics.csv")
    assert metrics.frames.tolist() == list(range(100, total + 1, 100))
    assert metrics.updates.is_monotonic_increasing
    assert torch.load(last, weights_only=True)["frames"] == total
