"""Every recipe trains with ``device=cuda`` (marked ``gpu``; skipped without CUDA).

Each case runs a few hundred frames of the recipe on the GPU: the learner's modules and
the loss live on the device, the collector's policy copy acts on CPU env data, and the run
folder's checkpoint loads on a CPU-only process. ``LOCO_TEST_DEVICE=cpu`` runs the same
cases on the CPU (to check the tests themselves where no GPU is lent).
"""

from __future__ import annotations

import os

import pytest
import torch
from conftest import make_cfg, train_in_process

DEVICE = os.environ.get("LOCO_TEST_DEVICE", "cuda")
pytestmark = [
    pytest.mark.gpu,
    pytest.mark.skipif(DEVICE == "cuda" and not torch.cuda.is_available(),
                       reason="needs a CUDA device (LOCO_TEST_DEVICE=cpu runs it on the CPU)"),
]

SHORT = ["progress=false", "eval_episodes=2", "total_frames=400", "frames_per_batch=100",
         "eval_every=400", "checkpoint_every=400"]
OFF = ["env=stand", "env.num_worlds=4", "collector.init_random_frames=100"]
RECIPES = {
    "sac": ["+algo=sac", "algo.hidden=[32,32]", *OFF],
    "sac_vec": ["+algo=sac_vec", "buffer.batch_size=16", "algo.actor.hidden=32",
                "algo.critic.hidden=32", *OFF],
    "ddpg": ["+algo=ddpg", "algo.hidden=[32,32]", *OFF],
    "ddpg_coord": ["+algo=ddpg_coord", "total_frames=400", "algo.milestone_episodes=1",
                   "algo.policy_hidden=[16]", "algo.critic_hidden=[32]", "buffer.batch_size=32",
                   "algo.stages=[{name: p0, kind: train_policy, policy: 0, frames: 200, "
                   "random_frames: 100}, {name: agg, kind: aggregate, frames: 200}]"],
    "ppo": ["+algo=ppo", "algo.hidden=[32,32]"],
    "ppo_imitation": ["+algo=ppo_imitation", "algo.hidden=[32,32]", "env.num_worlds=4",
                      "algo.minibatch_size=50"],
}


@pytest.mark.parametrize("name", list(RECIPES))
def test_recipe_trains_on_the_device_and_loads_on_cpu(name, tmp_run):
    from loco.evaluate import load_policy

    cfg = make_cfg(*RECIPES[name], *SHORT, f"device={DEVICE}")
    run = train_in_process(cfg, tmp_run)
    assert run.device.type == torch.device(DEVICE).type
    assert (tmp_run / "checkpoints" / "last.pt").exists()
    loaded = load_policy(tmp_run, device="cpu")
    env = loaded.make_env(single_world=True)
    with torch.no_grad():
        out = loaded.policy(env.reset())
    assert torch.isfinite(out["action"]).all()
    assert all(p.device.type == "cpu" for m in loaded.modules.values() for p in m.parameters())
