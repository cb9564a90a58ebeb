"""The learner's speed-ups compute what they replace: TD3's actor step through the first
critic only, critic ensembles looped instead of vmapped, and the fused Adam step."""

from __future__ import annotations

import copy

import torch
from tensordict import TensorDict
from torch import nn
from torchrl.data import Bounded
from torchrl.objectives import SACLoss, ValueEstimators
from torchrl.objectives import TD3Loss as TorchRLTD3Loss

from loco.algos.common import adam
from loco.models.heads import deterministic_actor, q_critic, tanh_normal_actor
from loco.objectives.td3 import TD3Loss

OBS, ACT = 6, 3
SPEC = Bounded(-torch.ones(ACT), torch.ones(ACT), shape=(ACT,))


def batch(b: int = 64) -> TensorDict:
    g = torch.Generator().manual_seed(1)
    td = TensorDict(observation=torch.randn(b, OBS, generator=g),
                    action=torch.rand(b, ACT, generator=g) * 2 - 1, batch_size=[b])
    td["next"] = TensorDict(observation=torch.randn(b, OBS, generator=g),
                            reward=torch.randn(b, 1, generator=g),
                            done=torch.zeros(b, 1, dtype=torch.bool),
                            terminated=torch.zeros(b, 1, dtype=torch.bool), batch_size=[b])
    return td


def td3_pair(**kw):
    torch.manual_seed(0)
    actor = deterministic_actor(OBS, SPEC, [16], "relu")
    critic = q_critic(OBS, ACT, [32, 32], "relu", layer_norm=True)
    args = dict(action_spec=SPEC, policy_noise=0.1, noise_clip=0.2, delay_actor=True,
                delay_qvalue=True)
    ours = TD3Loss(copy.deepcopy(actor), copy.deepcopy(critic), **args, **kw)
    ref = TorchRLTD3Loss(actor, critic, **args)
    ours.qvalue_network_params.data.copy_(ref.qvalue_network_params.data)
    ours.target_qvalue_network_params.data.copy_(ref.target_qvalue_network_params.data)
    # distinct twins, so that evaluating the wrong one would show
    for loss in (ours, ref):
        loss.qvalue_network_params.data[1].apply_(lambda p: p.mul_(-0.5))
        loss.make_value_estimator(ValueEstimators.TD0, gamma=0.9)
    return ours, ref


def grads(loss_value: torch.Tensor, params) -> list[torch.Tensor]:
    leaves = [p for p in params.flatten_keys().values() if p.requires_grad]
    return torch.autograd.grad(loss_value, leaves)


def test_td3_actor_loss_through_first_critic_equals_torchrl():
    ours, ref = td3_pair()
    a, meta_a = ours.actor_loss(batch())
    b, meta_b = ref.actor_loss(batch())
    assert torch.allclose(a, b, atol=1e-6)
    assert torch.allclose(meta_a["state_action_value_actor"][0],
                          meta_b["state_action_value_actor"][0], atol=1e-6)
    for x, y in zip(grads(a, ours.actor_network_params), grads(b, ref.actor_network_params)):
        assert torch.allclose(x, y, atol=1e-6)


def test_looped_critics_give_vmapped_losses():
    ours, ref = td3_pair(deactivate_vmap=True)
    torch.manual_seed(3)
    a = ours(batch())
    torch.manual_seed(3)  # the same target-policy noise
    b = ref(batch())
    for key in ("loss_actor", "loss_qvalue", "target_value"):
        assert torch.allclose(a[key], b[key], atol=1e-5), key
    torch.manual_seed(0)
    actor = tanh_normal_actor(OBS, SPEC, [16], "relu")
    critic = q_critic(OBS, ACT, [32, 32], "relu", layer_norm=True)
    sac = [SACLoss(copy.deepcopy(actor), copy.deepcopy(critic), action_spec=SPEC,
                   deactivate_vmap=loop) for loop in (False, True)]
    sac[1].load_state_dict(sac[0].state_dict())
    outs = []
    for loss in sac:
        loss.make_value_estimator(ValueEstimators.TD0, gamma=0.9)
        torch.manual_seed(5)
        outs.append(loss(batch()))
    for key in ("loss_actor", "loss_qvalue", "loss_alpha"):
        assert torch.allclose(outs[0][key], outs[1][key], atol=1e-5), key


def test_fused_adam_steps_like_torch_adam():
    torch.manual_seed(0)
    nets = [nn.Sequential(nn.Linear(5, 7), nn.ReLU(), nn.Linear(7, 2)) for _ in range(2)]
    nets[1].load_state_dict(nets[0].state_dict())
    opts = [torch.optim.Adam(nets[0].parameters(), 1e-2), adam(nets[1].parameters(), 1e-2)]
    assert opts[1].param_groups[0]["fused"]
    for _ in range(20):
        x = torch.randn(16, 5)
        for net, opt in zip(nets, opts):
            opt.zero_grad()
            net(x).pow(2).sum().backward()
            opt.step()
    for p, q in zip(nets[0].parameters(), nets[1].parameters()):
        assert torch.allclose(p, q, atol=1e-5)


def test_a_resumed_optimiser_keeps_its_fused_step_and_loads_the_saved_state():
    """A checkpoint from before the fused step (Adam's default flags) loads its moments into
    the fused Adam and leaves it fused."""
    from loco.loop.run import _load_named

    torch.manual_seed(0)
    net = nn.Linear(3, 2)
    old = torch.optim.Adam(net.parameters(), 1e-2)
    net(torch.randn(4, 3)).sum().backward()
    old.step()
    new = adam(net.parameters(), 1e-2)
    _load_named({"actor": new}, {"actor": old.state_dict()}, "optimiser")
    assert new.param_groups[0]["fused"] is True
    for p in net.parameters():
        torch.testing.assert_close(new.state[p]["exp_avg"], old.state[p]["exp_avg"])
