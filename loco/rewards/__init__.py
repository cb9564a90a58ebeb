"""Named reward terms and the reward spec that weights them (../shared/DESIGN.md "Reward vector").

A term is a small function ``term(s) -> np.ndarray [N]`` of a batched step state ``s`` (a
namespace of ``[N, ...]`` arrays that the task fills, attribute names listed per term),
registered by name with :func:`term`. A task's config chooses and weights them::

    reward:
      terms: {alive: 0.1, footstep: 10.0, velocity_cost: 1.0, effort_cost: 1.0}
      normalise: []        # terms whose weights are divided by the sum of their weights

Costs are negative term values with positive weights, so ``reward = terms @ weights``.
Adding a term = one decorated function in this package + one line of config.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

TermFn = Callable[[Any], np.ndarray]
TERMS: dict[str, TermFn] = {}


def term(name: str) -> Callable[[TermFn], TermFn]:
    """Register ``fn`` as reward term ``name`` (unique)."""

    def deco(fn: TermFn) -> TermFn:
        if name in TERMS:
            raise ValueError(f"reward term {name!r} is registered twice")
        TERMS[name] = fn
        fn.term_name = name  # type: ignore[attr-defined]
        return fn

    return deco


@dataclass
class RewardSpec:
    """Ordered term names and their weights; `compute` gives the [N, n_terms] vector."""

    names: list[str]
    weights: np.ndarray

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> RewardSpec:
        """``cfg`` = ``{terms: {name: weight}, normalise: [names]}`` (see module docs)."""
        terms = dict(cfg.get("terms") or {})
        if not terms:
            raise ValueError("reward config has no terms: set reward.terms: {name: weight}")
        unknown = [n for n in terms if n not in TERMS]
        if unknown:
            raise KeyError(f"unknown reward terms {unknown}; registered: {sorted(TERMS)}")
        names = list(terms)
        weights = np.array([float(terms[n]) for n in names])
        norm = list(cfg.get("normalise") or [])
        missing = [n for n in norm if n not in terms]
        if missing:
            raise KeyError(f"reward.normalise names terms {missing} that are not in reward.terms")
        if norm:
            idx = [names.index(n) for n in norm]
            total = weights[idx].sum()
            if total == 0:
                raise ValueError("reward.normalise: the weights of those terms sum to 0")
            weights[idx] /= total
        return cls(names, weights)

    def compute(self, s: Any, out: np.ndarray | None = None) -> np.ndarray:
        """Term values [N, n_terms] (finite: NaN/inf become 0)."""
        cols = [np.asarray(self._term(n, s), dtype=np.float64) for n in self.names]
        n = len(cols[0]) if cols else 0
        if out is None:
            out = np.empty((n, len(cols)), np.float32)
        for j, c in enumerate(cols):
            out[:, j] = c
        np.nan_to_num(out, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
        return out

    @staticmethod
    def _term(name: str, s: Any) -> Any:
        try:
            return TERMS[name](s)
        except AttributeError as e:  # the task's state lacks what the term reads
            raise KeyError(f"env.reward.terms.{name}: the term reads {e.name!r}, which this "
                           "task's state does not have; the term belongs to another task "
                           "(see the reward presets in conf/env/reward/)") from None

    def scalar(self, terms: np.ndarray) -> np.ndarray:
        """Weighted sum [N, 1] (paper 000 Eq. 7)."""
        return (terms @ self.weights.astype(terms.dtype))[:, None]

    def as_dict(self) -> dict[str, float]:
        return {n: float(w) for n, w in zip(self.names, self.weights)}


def norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis."""
    return np.sqrt(np.einsum("...i,...i->...", x, x))


def registered(names: Sequence[str] | None = None) -> list[str]:
    return sorted(TERMS) if names is None else [n for n in names if n in TERMS]


from loco.rewards import (  # noqa: E402,F401  (registers)
    imitation,
    imu,
    l2m,
    l2m2019_rounds,
    shaping,
    stand,
    stepping,
)
