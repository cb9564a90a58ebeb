"""The product benchmarks' own arithmetic (what they report must be counted, not guessed)."""

from __future__ import annotations

import importlib.util
import sys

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
