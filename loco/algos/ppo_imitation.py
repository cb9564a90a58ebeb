"""PPO with imitation for the transfemoral amputee (paper 002, section 3, Table 3.2).

The loss is the baseline recipe's (`loco.algos.ppo.make_loss`: TorchRL `ClipPPOLoss`, Eq.
3.1, clip 0.2, with GAE, gamma 0.999, lambda 0.9); the imitation lives in the task's reward
(0.6 imitation + 0.4 goal, Eq. 3.2-3.4, `conf/env/amputee_walk.yaml`). What differs from
`ppo` is the policy: an MLP of 2 x 312 tanh units with the action distribution of
`algo.action_dist` (`loco.models.ppo_actors`: the paper's multi-binary with paired motor
outputs, a state-independent-log-std Gaussian, or a scaled Beta) and a separate value MLP.

Behaviour-cloning pre-training on the reference trajectory (`algo.bc_pretrain`) is not
offered: the reference gives joint angles, while the policy outputs muscle excitations and
motor commands (no expert actions exist to clone), and the observation (Table 3.1) holds no
gait phase, so a phase-indexed target is not a function of what the policy sees.
"""

from __future__ import annotations

from omegaconf import DictConfig
from torch import nn

from loco.algos import ppo
from loco.algos.common import action_spec, obs_dim
from loco.loop.run import Run
from loco.models.heads import v_critic
from loco.models.ppo_actors import ppo_actor


def build(cfg: DictConfig, env) -> dict[str, nn.Module]:
    """Policy (`algo.action_dist`) and a separate value network (Table 3.2)."""
    a = cfg.algo
    if a.get("bc_pretrain", False):
        raise ValueError("algo.bc_pretrain=true is not supported: see the module docstring of "
                         "loco.algos.ppo_imitation (no expert actions, no phase observed).")
    n_obs = obs_dim(env)
    return {
        "actor": ppo_actor(
            str(a.action_dist), n_obs, action_spec(env), list(a.hidden), a.activation,
            squash=str(a.gaussian_squash), init_log_std=float(a.init_log_std),
        ),
        "critic": v_critic(n_obs, list(a.value_hidden), a.value_activation),
    }


def eval_policy(modules: dict[str, nn.Module]) -> nn.Module:
    return modules["actor"]


def train(cfg: DictConfig, run: Run) -> None:
    """The PPO loop of `loco.algos.ppo` over this recipe's actor and value network."""
    ppo.train(cfg, run, build_fn=build)
