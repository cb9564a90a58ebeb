"""Cut collected rollouts into overlapping fixed-length segments (paper 000 section 2.1,
R2D2): length L, stride L - overlap, never crossing an episode boundary.

Per episode of length E, windows start at 0, S, 2S, ... while they fit; when E is not
covered exactly, one more window is aligned to the episode end; an episode shorter than L
gives one window padded (by repeating its last step) with `mask` False on the padding.
Rollouts arrive in pieces, so each env's unfinished episode tail is kept until it can be
cut.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase


class Segmenter:
    """Stateful rollout -> segments cutter; call it on every collected batch."""

    def __init__(self, length: int = 10, overlap: int = 5):
        if not 0 <= overlap < length:
            raise ValueError(f"need 0 <= overlap < length, got overlap={overlap}, L={length}")
        self.length, self.stride = int(length), int(length - overlap)
        self._pending: dict[int, TensorDictBase] = {}
        self._first_done: dict[int, bool] = {}  # window at pending[0:L] already emitted

    def __call__(self, batch: TensorDictBase) -> TensorDictBase | None:
        """Segments `[K, L]` (with a `mask` key) completed by this `[T]` or `[N, T]` batch."""
        batch = batch.unsqueeze(0) if batch.ndim == 1 else batch
        if batch.ndim != 2:
            raise ValueError(f"expected a [T] or [N, T] rollout, got batch shape {batch.shape}")
        out = []
        for env in range(batch.shape[0]):
            seq = batch[env]
            if env in self._pending:
                seq = torch.cat([self._pending.pop(env), seq])
            starts, lengths = self._cut(seq, env)
            if starts:
                out.append(self._gather(seq, starts, lengths))
        return torch.cat(out) if out else None

    def _cut(self, seq: TensorDictBase, env: int) -> tuple[list[int], list[int]]:
        L, S = self.length, self.stride
        done = seq.get(("next", "done")).reshape(len(seq)).tolist()
        starts: list[int] = []
        lengths: list[int] = []
        a, first_done = 0, self._first_done.pop(env, False)
        ends = [i + 1 for i, d in enumerate(done) if d] + [len(seq)]
        for k, b in enumerate(ends):
            complete = k < len(ends) - 1
            if b <= a:
                continue
            s = S if first_done else 0
            last = 0 if first_done else None
            while a + s + L <= b:
                starts.append(a + s)
                lengths.append(L)
                last, s = s, s + S
            if complete:
                if last is None:  # shorter than L: one padded window
                    starts.append(a)
                    lengths.append(b - a)
                elif a + last + L != b:  # align one more window to the episode end
                    starts.append(b - L)
                    lengths.append(L)
                a, first_done = b, False
            else:
                keep = a + (last if last is not None else 0)
                self._pending[env] = seq[keep:]
                self._first_done[env] = last is not None
        return starts, lengths

    def _gather(self, seq: TensorDictBase, starts: list[int], lengths: list[int]):
        L = self.length
        start = torch.tensor(starts).unsqueeze(1)
        n = torch.tensor(lengths).unsqueeze(1)
        offset = torch.arange(L).unsqueeze(0)
        idx = start + torch.minimum(offset, n - 1)
        segs = seq[idx]
        segs.set("mask", offset.expand(len(starts), L) < n)
        return segs

    def reset(self) -> None:
        """Forget unfinished episode tails (e.g. after a resume)."""
        self._pending.clear()
        self._first_done.clear()
