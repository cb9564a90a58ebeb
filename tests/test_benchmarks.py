"""The product benchmarks' own arithmetic (what they report must be counted, not guessed)."""

from __future__ import annotations

import importlib.util
import sys

import pytest
import torch
from conftest import ROOT


def _module(name: str):
    path = ROOT / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"bench_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[f"bench_{name}"] = mod  # (its dataclasses look their module up)
    spec.loader.exec_module(mod)
    return mod


def test_learner_flops_are_counted_from_the_update_itself():
    lt = _module("learner_throughput")
    n, a, b = 32, 24, 16
    w = torch.randn(a, b, requires_grad=True)
    opt = torch.optim.SGD([w], 0.1)

    def step(x):
        opt.zero_grad()
        (x @ w).square().sum().backward()  # forward 2nab; backward (dW only) 2nab
        opt.step()

    learner = lt.Learner("toy", "32", lambda: torch.randn(n, a), step)
    assert lt.flops_per_update(learner, updates=3) == 4 * n * a * b


def test_matmul_peak_is_a_rate():
    lt = _module("learner_throughput")
    assert 0.1 < lt.matmul_peak(seconds=0.3, n=256) < 1e5


@pytest.mark.slow  # two trainings (~12 s)
def test_ppo_end_to_end_runs_each_world_count_and_reads_finished_folders(tmp_path):
    """The end-to-end benchmark trains the recipe per world count and seed, writes frames/s
    and the curves, and reads back a finished folder instead of rerunning it."""
    import pandas as pd

    bench = _module("ppo_imitation_end_to_end")
    out, runs = tmp_path / "res" / "e2e", tmp_path / "runs"
    args = ["--frames", "256", "--worlds", "4", "--seeds", "0", "--runs", str(runs),
            "--out", str(out), "--set", "frames_per_batch=128", "eval_every=128",
            "checkpoint_every=256", "eval_episodes=1", "algo.minibatch_size=64",
            "algo.hidden=[16]"]
    bench.main(args)
    table = pd.read_csv(out.with_suffix(".csv"))
    assert table.worlds.tolist() == [4] and (table.frames == 256).all()
    assert (table.fps_process > 0).all() and (table.fps_train > table.fps_process).all()
    assert out.with_suffix(".png").is_file() and "| 4 | 1 |" in out.with_suffix(".md").read_text()
    stamp = (runs / "n4_s0" / "metrics.csv").stat().st_mtime_ns
    bench.main(args)  # the finished folders are read back, not trained again
    assert (runs / "n4_s0" / "metrics.csv").stat().st_mtime_ns == stamp


def test_peer_sb3_names_the_install_when_sb3_is_missing(tmp_path):
    if importlib.util.find_spec("stable_baselines3") is not None:
        pytest.skip("stable_baselines3 is installed in this environment")
    bench = _module("peer_sb3")
    with pytest.raises(SystemExit, match="pip install --no-deps --target DIR stable-baselines3"):
        bench.main(["--sb3-path", str(tmp_path), "--runs", str(tmp_path / "runs")])
    assert not (tmp_path / "runs").exists()


def test_peer_sb3_table_is_the_rounds_medians(tmp_path):
    bench = _module("peer_sb3")
    rows = [{"seed": s, "frames": 100, "loco_frames_per_batch": 200, "loco_steps_s": lo,
             "sb3_steps_s": sb, "loco_eval_return": 300.0 + s, "sb3_eval_return": 250.0,
             "sb3_version": "x", "ratio": lo / sb}
            for s, (lo, sb) in enumerate([(30.0, 20.0), (10.0, 20.0), (22.0, 20.0)])]
    text = bench.write(rows, tmp_path / "peer", ["--frames", "100"])
    assert "| 200 | 3 | 22.0 | 20.0 | 1.10x | 301 | 250 |" in text
    assert (tmp_path / "peer.csv").is_file() and (tmp_path / "peer.md").read_text() == text
