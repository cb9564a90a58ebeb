"""Policy and critic distillation into a student that also sees the target field (paper 000
section 2.3, Eq. 17).

    J_pi = E_s E_{v~N(0, sigma)} KL(pi_s(.|s, v) || pi_t(.|s))
    J_Q  = E_s E_{v~N(0, sigma)} (Q_s(s, v, a_s) - Q_t(s, a_t))^2,  a_s ~ pi_s, a_t ~ pi_t

States come from the teacher's replay buffer; v is noise with the target field's shape, so
the student first learns to ignore it, then RL fine-tuning teaches it to use the field. The
KL of two tanh-squashed Gaussians equals the KL of their Gaussians (same bijection), so it
is exact. Both critics are twin vector critics (`VectorSACLoss`); the student's twins all
regress on the teacher's per-head minimum.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torch import distributions as D
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives.sac import compute_rsample_log_prob

from loco.objectives.sac_vec import VectorSACLoss


def gaussian_kl(loc_s, scale_s, loc_t, scale_t) -> torch.Tensor:
    """KL(N_s || N_t) summed over the last (action) dimension."""
    return D.kl_divergence(D.Normal(loc_s, scale_s), D.Normal(loc_t, scale_t)).sum(-1)


def with_field(obs: torch.Tensor, v: torch.Tensor, at: int | None = None) -> torch.Tensor:
    """The student's observation: the teacher's ``obs`` [B, n] with the field ``v`` [B, f]
    inserted at column ``at`` (None: appended)."""
    at = obs.shape[-1] if at is None else int(at)
    return torch.cat([obs[:, :at], v, obs[:, at:]], -1)


def without_field(obs: torch.Tensor, at: int, width: int) -> torch.Tensor:
    """The teacher's observation: the student's ``obs`` [B, n] without the ``width`` field
    columns from ``at`` (the inverse of `with_field`)."""
    return torch.cat([obs[:, :at], obs[:, at + width:]], -1)


class DistillationLoss(torch.nn.Module):
    """Eq. 17 between a teacher and a student `VectorSACLoss` (their actors and critics)."""

    def __init__(self, student: VectorSACLoss, teacher: VectorSACLoss, field_dim: int,
                 noise_std: float = 0.1, obs_key: str = "observation",
                 field_at: int | None = None):
        super().__init__()
        if student.head_names() != teacher.head_names():
            raise ValueError(f"student heads {student.head_names()} != teacher heads "
                             f"{teacher.head_names()}")
        self.student, self.teacher = student, teacher
        for p in teacher.parameters():
            p.requires_grad_(False)
        self.field_dim, self.noise_std, self.obs_key = int(field_dim), float(noise_std), obs_key
        self.field_at = field_at  # where the field sits in the student's observation (None: last)

    def _dist_params(self, loss: VectorSACLoss, td: TensorDictBase):
        with loss.actor_network_params.to_module(loss.actor_network, preserve_module_state=False):
            out = loss.actor_network.get_dist_params(td.clone(False))
            dist = loss.actor_network.get_dist(td.clone(False))
        return out["loc"], out["scale"], dist

    def forward(self, batch: TensorDictBase) -> TensorDictBase:
        obs = batch.get(self.obs_key).reshape(-1, batch.get(self.obs_key).shape[-1])
        v = torch.randn(obs.shape[0], self.field_dim, device=obs.device) * self.noise_std
        teacher_td = TensorDict({self.obs_key: obs}, batch_size=obs.shape[:1])
        student_td = TensorDict({self.obs_key: with_field(obs, v, self.field_at)},
                                batch_size=obs.shape[:1])
        with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
            loc_t, scale_t, dist_t = self._dist_params(self.teacher, teacher_td)
            a_t, _ = compute_rsample_log_prob(dist_t)
            teacher_td.set("action", a_t)
            q_t = self.teacher._q(teacher_td, self.teacher.qvalue_network_params).min(0)[0]
        with set_exploration_type(ExplorationType.RANDOM):
            loc_s, scale_s, dist_s = self._dist_params(self.student, student_td)
            a_s, _ = compute_rsample_log_prob(dist_s)
        loss_policy = gaussian_kl(loc_s, scale_s, loc_t, scale_t).mean()
        student_td.set("action", a_s.detach())
        q_s = self.student._q(student_td, self.student.qvalue_network_params)
        loss_critic = ((q_s - q_t) ** 2).sum(-1).sum(0).mean()
        return TensorDict(loss_distill_policy=loss_policy, loss_distill_critic=loss_critic,
                          batch_size=[])
