"""PPO with imitation for the transfemoral amputee (paper 002, section 3, Table 3.2).

The loss is the baseline recipe's (`loco.algos.ppo.make_loss`: TorchRL `ClipPPOLoss`, Eq.
3.1, clip 0.2, with GAE, gamma 0.999, lambda 0.9); the imitation lives in the task's reward
(0.6 imitation + 0.4 goal, Eq. 3.2-3.4, `conf/env/amputee_walk.yaml`). What differs from
`ppo` is the policy: an MLP of 2 x 312 tanh units with the action distribution of
`algo.action_dist` (`loco.models.ppo_actors`: the paper's multi-binary with paired motor
outputs, a state-independent-log-std Gaussian, or a scaled Beta) and a separate value MLP.

Imitation as a prior (`algo.bc_pretrain=true`, settings `algo.bc`): before PPO, the policy's
prosthesis-motor outputs are behaviour-cloned onto a PD tracker of the reference gait's
knee/ankle angles (`loco.algos.bc_prior`; muscles have no expert and are not cloned; needs
`env.observe_phase=true`).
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
    prepare = _bc_prior if cfg.algo.get("bc_pretrain", False) else None
    ppo.train(cfg, run, build_fn=build, prepare_fn=prepare)


def _bc_prior(cfg: DictConfig, run: Run, env, modules: dict[str, nn.Module]) -> dict:
    from loco.algos.bc_prior import pretrain

    return pretrain(cfg, env, modules["actor"])
