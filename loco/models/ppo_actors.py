"""PPO action distributions for paper 002 (section 3, section 4.2) over a bounded control box.

Three policies, chosen by ``algo.action_dist`` in ``loco.algos.ppo_imitation``:

- ``multibinary`` (paper 002 section 4.2, "Multicategorical probability distribution" and
  "Actuator activations"): one independent Bernoulli per output. A unidirectional control
  (range [low, high] with low >= 0, e.g. a muscle excitation in [0, 1]) is one bit
  b -> low + b (high - low). A bidirectional control (low < 0 < high, e.g. a prosthesis motor
  in [-1, 1]) gets the paper's pair of bits (b_hi, b_lo) and receives
  mid + half (b_hi - b_lo), i.e. -1, 0 or 1 on [-1, 1]. On the amputee (15 muscles, 2
  motors) the network has 19 outputs. The log-probability is that of the control vector the
  env receives: for a pair, P(+1) = p_hi (1 - p_lo), P(-1) = (1 - p_hi) p_lo,
  P(0) = p_hi p_lo + (1 - p_hi)(1 - p_lo) (the paper's joint 19-bit likelihood also tells
  (0, 0) from (1, 1), which the env cannot; the marginal is the exact likelihood of the
  action taken).
- ``gaussian``: a Gaussian with a learned state-independent log-std (section 4.2's
  alternative), either tanh-squashed to the box (TorchRL ``TanhNormal``) or clipped to
  it (``ClippedNormal``: the exact likelihood of the clipped action, Fujita and Maeda
  2018, so no clipping bias).
- ``beta``: a Beta distribution per control scaled to [low, high] (Chou et al. 2017),
  concentrations 1 + softplus(.) so it stays unimodal; bounded without clipping.

Which controls are bidirectional comes from the action spec's bounds, so the same code
serves the amputee (motors are the body YAML's ``motors``, the last two controls with range
[-1, 1]; muscles have [0, 1]) and any gymnasium box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict.nn import AddStateIndependentNormalScale, TensorDictModule
from torch import distributions as D
from torch import nn
from torchrl.data import TensorSpec
from torchrl.modules import ProbabilisticActor, TanhNormal

from loco.models.mlp import mlp

ACTION_DISTS = ("multibinary", "gaussian", "beta")
_EPS = 1e-6


def control_bounds(spec: TensorSpec) -> tuple[torch.Tensor, torch.Tensor]:
    """(low, high) of an unbatched bounded action spec, float32."""
    return spec.space.low.float().clone(), spec.space.high.float().clone()


def bidirectional(low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """Controls that take both signs (low < 0 < high): the paired outputs of multibinary."""
    return (low < 0) & (high > 0)


def multibinary_outputs(spec: TensorSpec) -> int:
    """Network outputs of the multibinary policy: 1 per control, 2 per bidirectional one
    (19 for the amputee's 15 muscles + 2 motors, paper 002 section 4.2)."""
    low, high = control_bounds(spec)
    return int(low.numel() + bidirectional(low, high).sum())


class PairedBernoulli(D.Distribution):
    """Independent Bernoulli bits, paired for bidirectional controls (module docstring).

    ``logits[..., K]``: first one per unidirectional control (in control order), then
    (hi, lo) pairs for each bidirectional control (in control order), as in paper 002 where
    the motors' bits are the last four of 19. Samples are control vectors ``[..., d]``.
    """

    arg_constraints: dict = {}
    has_rsample = False

    def __init__(self, logits: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> None:
        low, high = low.to(logits), high.to(logits)
        self.bi = bidirectional(low, high)
        self.uni_idx = torch.nonzero(~self.bi).flatten().to(logits.device)
        self.bi_idx = torch.nonzero(self.bi).flatten().to(logits.device)
        n_uni, n_bi = len(self.uni_idx), len(self.bi_idx)
        if logits.shape[-1] != n_uni + 2 * n_bi:
            raise ValueError(f"PairedBernoulli: {logits.shape[-1]} logits for {n_uni} "
                             f"one-bit and {n_bi} paired controls (need {n_uni + 2 * n_bi})")
        self.logits = logits
        self.low, self.high = low, high
        self.l_uni = logits[..., :n_uni]
        self.l_hi = logits[..., n_uni::2]
        self.l_lo = logits[..., n_uni + 1::2]
        super().__init__(logits.shape[:-1], low.shape, validate_args=False)

    # log P(m = -1), log P(m = 0), log P(m = +1) for each pair: [..., n_bi, 3]
    def _pair_log_probs(self) -> torch.Tensor:
        hi1, hi0 = F.logsigmoid(self.l_hi), F.logsigmoid(-self.l_hi)
        lo1, lo0 = F.logsigmoid(self.l_lo), F.logsigmoid(-self.l_lo)
        zero = torch.logaddexp(hi1 + lo1, hi0 + lo0)
        return torch.stack([hi0 + lo1, zero, hi1 + lo0], -1)

    def _to_action(self, bits_uni: torch.Tensor, m: torch.Tensor) -> torch.Tensor:
        lo, hi = self.low, self.high
        shape = bits_uni.shape[:-1] + lo.shape
        a = torch.empty(shape, dtype=self.logits.dtype, device=self.logits.device)
        u, b = self.uni_idx, self.bi_idx
        a[..., u] = lo[u] + bits_uni * (hi[u] - lo[u])
        a[..., b] = (lo[b] + hi[b]) / 2 + m * (hi[b] - lo[b]) / 2
        return a

    def sample(self, sample_shape: torch.Size | Sequence[int] = ()) -> torch.Tensor:
        shape = torch.Size(sample_shape)
        with torch.no_grad():
            bu = torch.bernoulli(torch.sigmoid(self.l_uni).expand(shape + self.l_uni.shape))
            bh = torch.bernoulli(torch.sigmoid(self.l_hi).expand(shape + self.l_hi.shape))
            bl = torch.bernoulli(torch.sigmoid(self.l_lo).expand(shape + self.l_lo.shape))
            return self._to_action(bu, bh - bl)

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        u, b = self.uni_idx, self.bi_idx
        lo, hi = self.low, self.high
        bits = ((value[..., u] - lo[u]) / (hi[u] - lo[u])).round()
        lp = -F.binary_cross_entropy_with_logits(
            self.l_uni.expand_as(bits), bits, reduction="none"
        ).sum(-1)
        m = ((value[..., b] - (lo[b] + hi[b]) / 2) / ((hi[b] - lo[b]) / 2)).round()
        idx = (m.clamp(-1, 1) + 1).long().unsqueeze(-1)
        pair = self._pair_log_probs()
        pair = pair.expand(idx.shape[:-1] + pair.shape[-1:])
        return lp + pair.gather(-1, idx).squeeze(-1).sum(-1)

    def entropy(self) -> torch.Tensor:
        p = torch.sigmoid(self.l_uni)
        h_uni = F.binary_cross_entropy_with_logits(self.l_uni, p, reduction="none").sum(-1)
        lp = self._pair_log_probs()
        return h_uni - (lp.exp() * lp).sum(-1).sum(-1)

    @property
    def mode(self) -> torch.Tensor:
        m = self._pair_log_probs().argmax(-1).to(self.logits.dtype) - 1
        return self._to_action((self.l_uni > 0).to(self.logits.dtype), m)

    @property
    def deterministic_sample(self) -> torch.Tensor:
        return self.mode

    @property
    def mean(self) -> torch.Tensor:
        pm = self._pair_log_probs().exp()
        return self._to_action(torch.sigmoid(self.l_uni), pm[..., 2] - pm[..., 0])


class ScaledBeta(D.Distribution):
    """Independent Beta(concentration1, concentration0) per control, on [low, high]."""

    arg_constraints: dict = {}
    has_rsample = True

    def __init__(self, concentration1: torch.Tensor, concentration0: torch.Tensor,
                 low: torch.Tensor, high: torch.Tensor) -> None:
        self.base = D.Beta(concentration1, concentration0, validate_args=False)
        self.low, self.high = low.to(concentration1), high.to(concentration1)
        self.width = self.high - self.low
        super().__init__(concentration1.shape[:-1], concentration1.shape[-1:],
                         validate_args=False)

    def rsample(self, sample_shape: torch.Size | Sequence[int] = ()) -> torch.Tensor:
        u = self.base.rsample(torch.Size(sample_shape)).clamp(_EPS, 1 - _EPS)
        return self.low + self.width * u

    def sample(self, sample_shape: torch.Size | Sequence[int] = ()) -> torch.Tensor:
        with torch.no_grad():
            return self.rsample(sample_shape)

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        u = ((value - self.low) / self.width).clamp(_EPS, 1 - _EPS)
        return (self.base.log_prob(u) - self.width.log()).sum(-1)

    def entropy(self) -> torch.Tensor:
        return (self.base.entropy() + self.width.log()).sum(-1)

    @property
    def mean(self) -> torch.Tensor:
        return self.low + self.width * self.base.mean

    @property
    def mode(self) -> torch.Tensor:
        a, b = self.base.concentration1, self.base.concentration0
        u = ((a - 1) / (a + b - 2).clamp_min(_EPS)).clamp(0, 1)
        return self.low + self.width * u

    @property
    def deterministic_sample(self) -> torch.Tensor:
        return self.mean


class ClippedNormal(D.Distribution):
    """Normal(loc, scale) per control, clipped to [low, high], with the clipped likelihood.

    log p(a) = log N(a; mu, sigma) inside the box, log Phi((low - mu) / sigma) at a = low and
    log Phi((mu - high) / sigma) at a = high (Fujita and Maeda 2018). ``entropy`` is the
    unclipped Gaussian's (the usual PPO exploration bonus on log-std).
    """

    arg_constraints: dict = {}
    has_rsample = False

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor,
                 low: torch.Tensor, high: torch.Tensor) -> None:
        self.normal = D.Normal(loc, scale, validate_args=False)
        self.low, self.high = low.to(loc), high.to(loc)
        super().__init__(loc.shape[:-1], loc.shape[-1:], validate_args=False)

    def sample(self, sample_shape: torch.Size | Sequence[int] = ()) -> torch.Tensor:
        with torch.no_grad():
            x = self.normal.sample(torch.Size(sample_shape))
            return torch.maximum(torch.minimum(x, self.high), self.low)

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        mu, sigma = self.normal.loc, self.normal.scale
        inside = self.normal.log_prob(value)
        at_low = torch.special.log_ndtr((self.low - mu) / sigma)
        at_high = torch.special.log_ndtr((mu - self.high) / sigma)
        lp = torch.where(value <= self.low, at_low, torch.where(value >= self.high, at_high,
                                                                 inside))
        return lp.sum(-1)

    def entropy(self) -> torch.Tensor:
        return self.normal.entropy().sum(-1)

    @property
    def mean(self) -> torch.Tensor:
        """E[clip(x)] in closed form: smooth in mu even outside the box (the clamped mode's
        gradient vanishes there, which stalled the BC prior's regression)."""
        mu, sigma = self.normal.loc, self.normal.scale
        a, b = (self.low - mu) / sigma, (self.high - mu) / sigma
        cdf_a, cdf_b = torch.special.ndtr(a), torch.special.ndtr(b)
        pdf = lambda z: torch.exp(-0.5 * z * z) / math.sqrt(2 * math.pi)  # noqa: E731
        return (self.low * cdf_a + self.high * (1 - cdf_b) + mu * (cdf_b - cdf_a)
                + sigma * (pdf(a) - pdf(b)))

    @property
    def mode(self) -> torch.Tensor:
        return torch.maximum(torch.minimum(self.normal.loc, self.high), self.low)

    @property
    def deterministic_sample(self) -> torch.Tensor:
        return self.mode


class _BetaParams(nn.Module):
    """Split [..., 2d] into two concentrations 1 + softplus(.) (unimodal Beta)."""

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        c1, c0 = x.chunk(2, -1)
        return 1.0 + F.softplus(c1), 1.0 + F.softplus(c0)


def _actor(net: nn.Module, obs_key: str, keys: list[str], spec: TensorSpec,
           dist: type[D.Distribution]) -> ProbabilisticActor:
    low, high = control_bounds(spec)
    return ProbabilisticActor(
        TensorDictModule(net, in_keys=[obs_key], out_keys=keys),
        in_keys=keys,
        spec=spec,
        distribution_class=dist,
        distribution_kwargs={"low": low, "high": high},
        return_log_prob=True,
    )


def ppo_actor(
    kind: str,
    obs_dim: int,
    action_spec: TensorSpec,
    hidden: Sequence[int],
    activation: str = "tanh",
    *,
    squash: str = "tanh",
    init_log_std: float = -0.5,
    obs_key: str = "observation",
) -> ProbabilisticActor:
    """The PPO policy of paper 002 with action distribution ``kind`` (module docstring).

    ``squash`` (gaussian only): ``tanh`` (TanhNormal) or ``clip`` (ClippedNormal);
    ``init_log_std``: initial state-independent log-std (gaussian only).
    """
    act_dim = int(action_spec.shape[-1])
    if kind == "multibinary":
        net = mlp(obs_dim, multibinary_outputs(action_spec), hidden, activation)
        return _actor(net, obs_key, ["logits"], action_spec, PairedBernoulli)
    if kind == "beta":
        net = nn.Sequential(mlp(obs_dim, 2 * act_dim, hidden, activation), _BetaParams())
        return _actor(net, obs_key, ["concentration1", "concentration0"], action_spec,
                      ScaledBeta)
    if kind == "gaussian":
        dists = {"tanh": TanhNormal, "clip": ClippedNormal}
        if squash not in dists:
            raise ValueError(f"algo.gaussian_squash={squash!r}: choose 'tanh' or 'clip'")
        # The parameter is the log-std (exp mapping), so it starts at init_log_std.
        net = nn.Sequential(
            mlp(obs_dim, act_dim, hidden, activation),
            AddStateIndependentNormalScale(act_dim, scale_lb=1e-4, init_value=init_log_std),
        )
        return _actor(net, obs_key, ["loc", "scale"], action_spec, dists[squash])
    raise ValueError(f"algo.action_dist={kind!r}: choose one of {list(ACTION_DISTS)}")
