"""n-step transitions for the plain replay buffer: TorchRL's `MultiStepTransform`, with the
window's end flags, then flattened to transitions.

`MultiStepTransform` (torchrl 0.15) sums the rewards of up to n steps and moves
``next`` to the window's last state, but leaves ``("next", "terminated")`` at the first
step's value: a window that runs into a fall would bootstrap from the fallen state. Here
the done keys are read at the window's end, so such a transition has target
sum_k gamma^k r_{t+k} with no bootstrap, and ``steps_to_next_obs`` gives the value
estimators gamma^m (TD0Estimator reads it).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs import MultiStepTransform, Transform

try:  # private in torchrl 0.15 (pinned in pyproject.toml)
    from torchrl.envs.transforms.rb_transforms import _multi_step_func
except ImportError as err:  # pragma: no cover - only with another torchrl
    raise ImportError("loco.buffers.nstep needs torchrl==0.15.0 (pyproject.toml pins it); "
                      "reinstall with `pip install -e .`") from err


def _as_rollout(td: TensorDictBase) -> TensorDictBase:
    """Rollouts as `[rows, T]`: `[T]` -> `[1, T]`, `[W, N, T]` (workers x worlds) -> `[W*N, T]`.
    Rows must come in the same order at every extend (sync, multi and ray collectors do)."""
    if td.ndim == 1:
        return td.unsqueeze(0)
    return td.reshape(-1, td.shape[-1])


class FlattenTransitions(Transform):
    """Stores `[N, T]` rollouts as N*T transitions (what a 1-D storage holds)."""

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict.reshape(-1)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict


class NStepTransitions(MultiStepTransform):
    """n-step transitions from `[N, T]` rollouts (time last), flattened for a 1-D storage.

    The last n steps of each extend wait for the next one (TorchRL's behaviour), so a
    window spans collector batches; windows stop at ``done`` and never cross episodes.
    `drop_pending` forgets the waiting steps when a new collector starts (its reset would
    otherwise join them to new episodes); they are not checkpointed either, so a resumed
    run loses at most n steps per world.
    """

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase | None:
        if not self._validated:
            self._validate()
        total = self._append_tensordict(_as_rollout(tensordict))
        if total.shape[-1] <= self.n_steps:
            return None
        out = _multi_step_func(total, done_key=self.done_key, done_keys=self.done_keys,
                               reward_keys=self.reward_keys, mask_key=self.mask_key,
                               n_steps=self.n_steps, gamma=self.gamma)
        steps = out.get("steps_to_next_obs")  # [N, T] steps summed (1..n)
        end = torch.arange(total.shape[-1], device=steps.device) + steps.long() - 1
        for key in self.done_keys:
            flag = total.get(("next", key), None)
            if flag is None:
                continue
            idx = end.view(*end.shape, *([1] * (flag.ndim - end.ndim))).expand_as(flag)
            out.set(("next", key), flag.gather(1, idx))
        return out[..., : -self.n_steps].reshape(-1)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict


def drop_pending(buffer) -> None:
    """Forget the n-step steps waiting in `buffer`'s transform (call before a new collector
    resets the envs; a no-op for other buffers)."""
    for t in getattr(buffer, "transform", None) or []:
        if isinstance(t, NStepTransitions):
            t._buffer = None
