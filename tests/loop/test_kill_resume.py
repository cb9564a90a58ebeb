"""A run killed with SIGKILL resumes from its last checkpoint; metrics have no gaps or
duplicates; `loco.evaluate` works on the result."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import torch
from conftest import ROOT, loco_cli

ARGS = [
    "+algo=ddpg", "progress=false", "algo.hidden=[32,32]", "frames_per_batch=100",
    "collector.init_random_frames=200", "buffer.batch_size=64", "algo.utd_ratio=0.5",
    "total_frames=1600", "checkpoint_every=400", "eval_every=800", "eval_episodes=1",
]


def _kill_after(run_dir, args: list[str], frames: int) -> dict:
    """Start `loco.train args` into run_dir, SIGKILL it once its last checkpoint has
    `frames` or more; the checkpoint it left."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "loco.train", *args, f"hydra.run.dir={run_dir}"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    last = run_dir / "checkpoints" / "last.pt"
    deadline = time.time() + 240
    try:
        while time.time() < deadline and proc.poll() is None:
            if last.is_file() and torch.load(last, weights_only=True)["frames"] >= frames:
                break
            time.sleep(0.2)
        assert proc.poll() is None, f"run ended before it could be killed: {proc.stderr.read()}"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    return torch.load(last, weights_only=True)


def test_sigkill_then_resume(tmp_path):
    run_dir = tmp_path / "run"
    last = run_dir / "checkpoints" / "last.pt"
    killed_at = _kill_after(run_dir, ARGS, 800)["frames"]
    assert 800 <= killed_at < 1600

    done = loco_cli("loco.train", f"resume={run_dir}", "progress=false")
    assert done.returncode == 0, done.stderr[-3000:]
    metrics = pd.read_csv(run_dir / "metrics.csv")
    assert metrics.frames.tolist() == list(range(100, 1601, 100))
    assert metrics.updates.is_monotonic_increasing
    assert pd.read_csv(run_dir / "eval.csv").frames.tolist() == [800, 1600]
    assert torch.load(last, weights_only=True)["frames"] == 1600

    ev = loco_cli("loco.evaluate", f"run={run_dir}", "episodes=1")
    assert ev.returncode == 0, ev.stderr[-3000:]
    assert "eval_return=" in ev.stdout


def test_sigterm_saves_at_a_batch_boundary_then_resumes(tmp_path):
    """A scheduler's SIGTERM (`kill <pid>`) stops after the current batch with a checkpoint of
    exactly the frames logged, between periodic checkpoints; the run then resumes."""
    run_dir = tmp_path / "run"
    args = [a for a in ARGS if not a.startswith("checkpoint_every")] + ["checkpoint_every=0"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "loco.train", *args, f"hydra.run.dir={run_dir}"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    metrics_csv = run_dir / "metrics.csv"
    deadline = time.time() + 240
    try:
        while time.time() < deadline and proc.poll() is None:
            if metrics_csv.is_file() and len(metrics_csv.read_text().splitlines()) > 6:
                break
            time.sleep(0.1)
        assert proc.poll() is None, f"run ended before the signal: {proc.stderr.read()}"
        os.kill(proc.pid, signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143 and "stopped at frame" in out, (out[-2000:], err[-2000:])
    assert f"python -m loco.train resume={run_dir}" in out and "Traceback" not in err
    assert f"run folder: {run_dir}" in out
    stopped_at = torch.load(run_dir / "checkpoints" / "last.pt", weights_only=True)["frames"]
    assert 500 <= stopped_at < 1600  # checkpoint_every=0: only the stop wrote it
    assert pd.read_csv(metrics_csv).frames.iloc[-1] == stopped_at

    done = loco_cli("loco.train", f"resume={run_dir}", "progress=false")
    assert done.returncode == 0, done.stderr[-3000:]
    assert pd.read_csv(metrics_csv).frames.tolist() == list(range(100, 1601, 100))


@pytest.mark.slow
def test_a_staged_run_killed_inside_a_stage_resumes_there(tmp_path):
    """SIGKILL inside the second stage of a staged run: the resume finishes that stage
    from its checkpoint and goes on to the next; every stage has its milestone row."""
    run_dir = tmp_path / "run"
    stages = ("stages=[{name:a,frames:1000},{name:b,frames:1000,set:{algo:{lr_actor:1e-4}}},"
              "{name:c,frames:1000,replay:empty}]")
    args = [a for a in ARGS if not a.startswith("total_frames")] + ["total_frames=3000"]
    payload = _kill_after(run_dir, [*args, stages], 1500)
    assert 1500 <= payload["frames"] < 2000 and payload["extra"]["run_stage"] == 1
    assert payload["stage_config"]["algo"]["lr_actor"] == 1e-4

    done = loco_cli("loco.train", f"resume={run_dir}", "progress=false")
    assert done.returncode == 0, done.stderr[-3000:]
    metrics = pd.read_csv(run_dir / "metrics.csv")
    assert metrics.frames.tolist() == list(range(100, 3001, 100))
    assert pd.read_csv(run_dir / "stages.csv").stage.tolist() == ["a", "b", "c"]
    assert all((run_dir / "checkpoints" / f"stage_{k}_{n}.pt").is_file()
               for k, n in enumerate("abc"))
