"""A run: one folder with its config, metrics, checkpoints and evaluations.

`Run` is the shared state a recipe reports to: it counts frames and updates, writes the
metrics row of each collector batch, evaluates and checkpoints on schedule, and restores
all of it on `resume=<run dir>`. Recipes own their modules and their update step.
"""

from __future__ import annotations

import functools
import math
import random
import signal
import threading
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase
from tqdm import tqdm

from loco.envs import env_state as get_env_state
from loco.envs import make_env
from loco.imports import import_object
from loco.loop import checkpoint as ckpt
from loco.loop.collectors import make_collector
from loco.loop.config import check_same_config, resolve_device
from loco.loop.env_info import FILE as ENV_INFO
from loco.loop.env_info import write_env_info
from loco.loop.evaluation import evaluate_policy
from loco.loop.guards import check_batch_finite
from loco.loop.metrics import CsvTable, Metrics


def _crossed(before: int, after: int, every: int) -> bool:
    return every > 0 and after // every > before // every


@dataclass
class Run:
    """Counters, schedule and persistence of one training run (see module docstring)."""

    cfg: DictConfig
    dir: Path
    device: torch.device
    frames: int = 0
    updates: int = 0
    wall_time: float = 0.0
    best_return: float = -math.inf
    env_state: dict[str, Any] = field(default_factory=dict)
    modules: dict[str, torch.nn.Module] = field(default_factory=dict)
    optims: dict[str, torch.optim.Optimizer] = field(default_factory=dict)
    buffer: Any = None
    eval_policy: TensorDictModuleBase | None = None
    metrics: Metrics | None = None
    reward_term_names: list[str] | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # recipe state saved in checkpoints
    _payload: dict[str, Any] | None = None
    _eval_env: EnvBase | None = None
    _assist: Any = None  # the in-process training env's `loco.envs.assist.Assist`, if any
    _blend: Any = None  # its `loco.envs.tasks.start_curriculum.BlendCurriculum`, if any
    _recent_return: float = math.nan
    _clock: float = field(default_factory=time.perf_counter)
    stop_requested: bool = False  # set by SIGTERM: stop (and save) at the next batch's end

    # ---- setup -------------------------------------------------------------------------
    @classmethod
    def open(cls, cfg: DictConfig, run_dir: Path) -> Run:
        """Create the folder (fresh run) or read its last checkpoint (resume)."""
        run = cls(cfg=cfg, dir=Path(run_dir), device=resolve_device(cfg.device))
        _buffer_mode(cfg)  # a bad checkpoint.buffer fails now, not at the first checkpoint
        if cfg.get("num_threads"):
            torch.set_num_threads(int(cfg.num_threads))
        run.dir.mkdir(parents=True, exist_ok=True)
        last = run.ckpt_dir / "last.pt"
        if cfg.get("resume") and last.is_file():
            payload = ckpt.load_file(last)
            check_same_config(OmegaConf.create(payload["config"]), cfg, f"checkpoint {last}",
                              int(payload["frames"]))
            run._payload = payload
            run.frames, run.updates = int(payload["frames"]), int(payload["updates"])
            run.wall_time = float(payload["wall_time"])
            run.best_return = float(payload["best_return"])
            run.env_state = dict(payload["env_state"])
            run.extra = dict(payload.get("extra", {}))
        else:
            torch.manual_seed(int(cfg.seed))
            np.random.seed(int(cfg.seed))
            random.seed(int(cfg.seed))
        OmegaConf.save(cfg, run.dir / "config.yaml", resolve=True)
        run.metrics = Metrics(run.dir, cfg.logger.backends, cfg.logger)
        # Rows past the checkpoint were written after it; the resumed run writes them again.
        run.metrics.truncate_after(run.frames)
        CsvTable(run.dir / "milestones.csv").truncate_after(run.frames)
        return run

    @property
    def ckpt_dir(self) -> Path:
        return self.dir / "checkpoints"

    def env_fn(self, seed_offset: int = 0, single_world: bool = False) -> functools.partial:
        """Picklable env factory for collectors (worker processes build their own env);
        `single_world` builds the evaluation env: one world of a batched env, with the
        `eval_env` overrides (e.g. `+eval_env.reference_init=0`: evaluate from standing)."""
        env_cfg = OmegaConf.to_container(self.cfg.env, resolve=True)
        if single_world:
            env_cfg = eval_env_config(env_cfg, self.cfg)
        else:
            if isinstance(env_cfg.get("assist"), dict) and "assist_scale" in self.extra:
                env_cfg["assist"]["resumed_scale"] = float(self.extra["assist_scale"])
            if env_cfg.get("reference_init_blend_adapt") and "blend_lo" in self.extra:
                adapt = env_cfg["reference_init_blend_adapt"]
                adapt["resumed"] = float(self.extra["blend_lo"])
                adapt["resumed_episodes"] = int(self.extra.get("blend_episodes", 0))
                adapt["resumed_pending"] = list(self.extra.get("blend_pending", []))
        seed = int(self.cfg.seed) + seed_offset + self.frames
        return functools.partial(make_env, env_cfg, seed=seed, env_state=self.env_state or None)

    def make_env(self, seed_offset: int = 0, single_world: bool = False) -> EnvBase:
        """Build an env in this process; the first call fixes the env's transform state."""
        env = self.env_fn(seed_offset, single_world)()
        if not self.env_state:
            self.env_state = get_env_state(env)
        if not (self.dir / ENV_INFO).is_file():  # actuator/group/term names for analysis
            write_env_info(self.dir, env)
        names = getattr(getattr(env, "base_env", env), "reward_term_names", None)
        if names is not None:
            self.reward_term_names = list(names)
        return env

    def track(
        self,
        modules: Mapping[str, torch.nn.Module],
        optims: Mapping[str, torch.optim.Optimizer],
        eval_policy: TensorDictModuleBase,
        buffer: Any = None,
    ) -> None:
        """Register what a checkpoint holds; on resume, load it all back now (first call
        only: a staged recipe calls this again at each stage with new modules)."""
        self.modules, self.optims = dict(modules), dict(optims)
        self.eval_policy, self.buffer = eval_policy, buffer
        if self._payload is None:
            return
        p, self._payload = self._payload, None
        _load_named(self.modules, p["modules"], "module")
        _load_named(self.optims, p["optims"], "optimiser")
        ckpt.set_rng_state(p["rng"])
        if buffer is not None and p.get("buffer_dir"):
            folder = self.ckpt_dir / p["buffer_dir"]
            if folder.is_dir():
                ckpt.compact_dumps(buffer).loads(folder)
            else:  # a light copy of the run (checkpoints/last.pt only)
                warnings.warn(f"{folder} (the replay buffer last.pt refers to) is missing; "
                              "resuming with an empty buffer", stacklevel=2)

    def collector(
        self, policy: TensorDictModuleBase, random_frames: int = 0, until: int | None = None
    ):
        """Collector for the frames from now to `until` (default: total_frames)."""
        self._clock = time.perf_counter()
        cfg = self.cfg
        if until is not None:
            cfg = OmegaConf.merge(cfg, {"total_frames": int(until)})
        collector = make_collector(cfg, self.env_fn(), policy, self.frames, self.device,
                                   random_frames)
        task = _training_task(collector)
        self._assist = getattr(task, "assist", None)
        self._blend = getattr(getattr(task, "ref_start", None), "curriculum", None)
        if (self._assist is None and cfg.collector.name != "sync"
                and ((cfg.env.get("assist") or {}).get("adapt"))):
            warnings.warn(f"env.assist.adapt with collector={cfg.collector.name}: each worker's "
                          "env lowers its own assist, unlogged in metrics.csv, and a resumed "
                          "run restarts it at env.assist.scale; use collector=sync to track "
                          "it", stacklevel=2)
        if (self._blend is None and cfg.collector.name != "sync"
                and cfg.env.get("reference_init_blend_adapt")):
            warnings.warn(f"env.reference_init_blend_adapt with collector={cfg.collector.name}: "
                          "each worker's env paces its own start blend, unlogged in "
                          "metrics.csv, and a resumed run restarts it; use collector=sync to "
                          "track it", stacklevel=2)
        return collector

    @property
    def done(self) -> bool:
        return self.frames >= int(self.cfg.total_frames)

    # ---- per batch ---------------------------------------------------------------------
    def check(self, batch: TensorDictBase) -> None:
        """Refuse a batch with NaN/inf before it reaches any buffer."""
        check_batch_finite(batch, self.frames + batch.numel())

    def record(
        self,
        batch: TensorDictBase,
        losses: Mapping[str, float] | None = None,
        updates: int = 0,
        **extra: float,
    ) -> dict[str, float] | None:
        """Count the batch, write its metrics row, then evaluate/checkpoint if due.

        Returns the evaluation result when one ran."""
        before = self.frames
        self.frames += batch.numel()
        self.updates += updates
        now = time.perf_counter()
        elapsed, self._clock = now - self._clock, now
        self.wall_time += elapsed
        row: dict[str, Any] = {
            "frames": self.frames,
            "updates": self.updates,
            "wall_time": round(self.wall_time, 3),
            "fps": batch.numel() / max(elapsed, 1e-9),
        }
        row.update(_episode_stats(batch, self.reward_term_names))
        if self._assist is not None:  # the training assist's scale (it may adapt)
            row["assist_scale"] = self._assist.scale
        if self._blend is not None:  # the start blend's self-paced lower bound
            row["blend_lo"] = self._blend.lo
        if not math.isnan(row["episode_return"]):
            self._recent_return = row["episode_return"]
        row.update({k: float(v) for k, v in (losses or {}).items()})
        row.update({k: float(v) for k, v in extra.items()})
        self.metrics.log_train(row)
        self._progress(row)
        every_eval, every_ckpt = int(self.cfg.eval_every), int(self.cfg.checkpoint_every)
        result = None
        if _crossed(before, self.frames, every_eval) or (self.done and every_eval > 0):
            result = self.evaluate()
        if _crossed(before, self.frames, every_ckpt) or self.done:
            self.save(final=self.done)
        self._clock = time.perf_counter()  # eval/checkpoint time is not counted as fps
        if self.stop_requested:  # between batches: modules, optimisers and counters agree
            raise StopRequested(f"SIGTERM at frame {self.frames}")
        return result

    def _progress(self, row: Mapping[str, Any]) -> None:
        if not self.cfg.get("progress", True):
            return
        if not hasattr(self, "_bar"):
            self._bar = tqdm(
                total=int(self.cfg.total_frames), initial=int(row["frames"]),
                unit="frame", dynamic_ncols=True,
            )
        self._bar.n = int(row["frames"])
        self._bar.set_postfix(fps=f"{row['fps']:.0f}", ret=f"{self._recent_return:.1f}")

    # ---- evaluation and checkpoints ----------------------------------------------------
    def evaluate(self) -> dict[str, float]:
        if self._eval_env is None:
            self._eval_env = self.make_env(seed_offset=1_000_003, single_world=True)
        result = evaluate_policy(
            self._eval_env, self.eval_policy, int(self.cfg.eval_episodes), _max_steps(self.cfg)
        )
        self.metrics.log_eval({"frames": self.frames, **result})
        if result["eval_return"] > self.best_return:
            self.best_return = result["eval_return"]
            ckpt.save_file(self._payload_now(with_training_state=False), self.ckpt_dir / "best.pt")
        return result

    def _payload_now(self, with_training_state: bool = True) -> dict[str, Any]:
        if self._assist is not None:  # a resumed run continues at this scale
            self.extra["assist_scale"] = self._assist.scale
        if self._blend is not None:  # and at this start blend bound, its counts kept
            self.extra["blend_lo"] = self._blend.lo
            self.extra["blend_episodes"] = self._blend.episodes
            self.extra["blend_pending"] = list(self._blend.forward)
        payload: dict[str, Any] = {
            "loco_checkpoint": ckpt.FORMAT,
            "config": OmegaConf.to_container(self.cfg, resolve=True),
            "frames": self.frames,
            "updates": self.updates,
            "wall_time": self.wall_time,
            "best_return": self.best_return,
            "env_state": self.env_state,
            "modules": {k: m.state_dict() for k, m in self.modules.items()},
            "extra": self.extra,
        }
        if with_training_state:
            payload["optims"] = {k: o.state_dict() for k, o in self.optims.items()}
            payload["rng"] = ckpt.rng_state()
        return payload

    def save(self, final: bool = False) -> Path:
        """Write checkpoints/last.pt, with the replay buffer at every checkpoint
        (`checkpoint.buffer=true`) or only at the run's end and at a stop (`stop`, default)."""
        payload = self._payload_now()
        keep: set[str] = set()
        mode = _buffer_mode(self.cfg)
        if self.buffer is not None and (mode == "always" or (mode == "stop" and final)):
            payload["buffer_dir"] = ckpt.save_buffer(self.buffer, self.ckpt_dir, self.frames)
            keep.add(payload["buffer_dir"])
        path = self.ckpt_dir / "last.pt"
        ckpt.save_file(payload, path)
        ckpt.prune_buffers(self.ckpt_dir, keep)
        if self.cfg.checkpoint.get("snapshots", False):  # the policy as it was at this frame
            ckpt.save_file(self._payload_now(with_training_state=False),
                           self.ckpt_dir / f"{snapshot_name(self.frames)}.pt")
        return path

    def close(self) -> None:
        if hasattr(self, "_bar"):
            self._bar.close()
        if getattr(self, "metrics", None) is not None:
            self.metrics.close()
        if self._eval_env is not None and not self._eval_env.is_closed:
            self._eval_env.close()


def _training_task(collector: Any) -> Any:
    """The task of a collector's in-process env (sync collector), else None."""
    env = getattr(collector, "env", None)
    while env is not None and not hasattr(env, "task") and hasattr(env, "base_env"):
        env = env.base_env
    return getattr(env, "task", None)


def _load_named(targets: Mapping[str, Any], states: Mapping[str, Any], what: str) -> None:
    missing = sorted(set(targets) - set(states))
    if missing:
        raise KeyError(
            f"checkpoint has no {what} state for {missing}; it comes from another recipe."
        )
    for name, target in targets.items():
        target.load_state_dict(states[name])


def _max_steps(cfg: DictConfig) -> int:
    return int(cfg.env.get("max_episode_steps") or 100_000)


def _episode_stats(batch: TensorDictBase, term_names: list[str] | None = None) -> dict[str, float]:
    """Mean return/length (and per-term returns, `term_<name>`) of the episodes that ended
    in this batch; NaN when none did."""
    nxt = batch["next"]
    done = nxt["done"]
    mask = done.reshape(done.shape[: batch.ndim])
    count = int(mask.sum())
    terms = nxt.get("episode_reward_terms", None)
    names = term_names or ([f"{i}" for i in range(terms.shape[-1])] if terms is not None else [])
    if count == 0:
        out = {"episode_return": math.nan, "episode_length": math.nan, "episodes": 0}
        out.update({f"term_{n}": math.nan for n in names})
        return out
    ret = nxt["episode_reward"][mask].reshape(count, -1).sum(-1)
    out = {"episode_return": float(ret.mean()), "episodes": count}
    if terms is not None:
        per_term = terms[mask].reshape(count, -1).mean(0)
        out.update({f"term_{n}": float(v) for n, v in zip(names, per_term)})
    steps = nxt.get("step_count", None)
    out["episode_length"] = float(steps[mask].float().mean()) if steps is not None else math.nan
    return out


def eval_env_config(env_cfg: dict, cfg: DictConfig) -> dict:
    """The env config evaluations use: one world, `cfg.eval_env` merged on top (nested
    keys too: `+eval_env.imitation.max_error=null` leaves the other imitation keys), and a
    training assist's `adapt` schedule and per-episode `draw` and the start blend's
    curriculum dropped (evaluations measure at a fixed assist and start range)."""
    out = dict(env_cfg)
    if "num_worlds" in out:
        out["num_worlds"] = 1
    extra = cfg.get("eval_env") or {}
    merged = OmegaConf.to_container(OmegaConf.merge(out, extra), resolve=True)
    if isinstance(merged.get("assist"), dict):
        merged["assist"].pop("adapt", None)
        merged["assist"].pop("draw", None)
    merged.pop("reference_init_blend_adapt", None)
    return merged


def snapshot_name(frames: int) -> str:
    """`checkpoint.snapshots`' name for the modules at `frames` (a `load_policy` checkpoint)."""
    return f"frames_{int(frames):09d}"


def _buffer_mode(cfg: DictConfig) -> str:
    """`checkpoint.buffer`: true -> "always", "stop" -> "stop", false -> "never"."""
    mode = cfg.checkpoint.get("buffer", False)
    if mode is True or mode is False:
        return "always" if mode else "never"
    if str(mode) != "stop":
        raise ValueError(f"checkpoint.buffer={mode!r}: use true (every checkpoint), stop (at "
                         "the end and when stopped, the default) or false (never)")
    return "stop"


class StopRequested(KeyboardInterrupt):
    """Raised by `Run.record` after a SIGTERM (a scheduler's pre-emption, `kill <pid>`)."""


def run_recipe(cfg: DictConfig) -> Run:
    """Open the run folder Hydra chose and hand it to `algo.recipe`'s `train(cfg, run)`.

    Ctrl-C saves a checkpoint where it lands; SIGTERM lets the current batch finish first."""
    from hydra.core.hydra_config import HydraConfig

    recipe = import_object(cfg.algo.recipe)
    run = Run.open(cfg, Path(HydraConfig.get().runtime.output_dir))
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM,
                                 lambda *_: setattr(run, "stop_requested", True))
    try:
        recipe.train(cfg, run)
    except KeyboardInterrupt:
        path = run.save(final=True)
        print(f"\ninterrupted at frame {run.frames}; checkpoint {path}; continue with "
              f"`python -m loco.train resume={run.dir}`", flush=True)
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        run.close()
    return run
