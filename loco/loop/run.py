"""A run: one folder with its config, metrics, checkpoints and evaluations.

`Run` is the shared state a recipe reports to: it counts frames and updates, writes the
metrics row of each collector batch, evaluates and checkpoints on schedule, and restores
all of it on `resume=<run dir>`. Recipes own their modules and their update step.
"""

from __future__ import annotations

import functools
import logging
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
from tqdm.contrib.logging import logging_redirect_tqdm

from loco.envs import env_state as get_env_state
from loco.envs import make_env
from loco.envs.curriculum import curricula_state, env_curricula, for_evaluation, paced_keys
from loco.errors import StopRequested
from loco.imports import import_object
from loco.loop import checkpoint as ckpt
from loco.loop.collectors import make_collector
from loco.loop.config import check_same_config, resolve_device
from loco.loop.env_info import FILE as ENV_INFO
from loco.loop.env_info import write_env_info
from loco.loop.evaluation import evaluate_policy, evaluation_seed
from loco.loop.guards import check_batch_finite
from loco.loop.metrics import CsvTable, Metrics
from loco.loop.stages import snapshot_path, stage_at, stage_bounds, stage_config, stage_list


def _crossed(before: int, after: int, every: int) -> bool:
    return every > 0 and after // every > before // every


log = logging.getLogger("loco")  # under `python -m loco.train`: the console and train.log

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
    _curricula: dict[str, Any] = field(default_factory=dict)  # the training env's, by name
    root_cfg: DictConfig | None = None  # the whole run's config (config.yaml); `cfg` is the
    #                                     stage's in a staged run (`loco.loop.stages`)
    stage: int | None = None  # the stage running now (staged runs)
    stage_start: int = 0  # the frame count at which it began
    _stages: list[Any] = field(default_factory=list)
    _recent_return: float = math.nan
    _last_eval: float = math.nan  # the last evaluation's return (the progress bar shows it)
    _clock: float = field(default_factory=time.perf_counter)
    stop_requested: bool = False  # set by SIGTERM: stop (and save) at the next batch's end

    def __post_init__(self) -> None:
        if self.root_cfg is None:
            self.root_cfg = self.cfg

    # ---- setup -------------------------------------------------------------------------
    @classmethod
    def open(cls, cfg: DictConfig, run_dir: Path) -> Run:
        """Create the folder (fresh run) or read its last checkpoint (resume)."""
        run = cls(cfg=cfg, dir=Path(run_dir), device=resolve_device(cfg.device), root_cfg=cfg)
        run._stages = stage_list(cfg)  # a bad stage fails now, not when it is reached
        for k in range(len(run._stages)):
            stage_config(cfg, k, run.dir)
        _buffer_mode(cfg)  # a bad checkpoint.buffer fails now, not at the first checkpoint
        if cfg.get("num_threads"):
            torch.set_num_threads(int(cfg.num_threads))
        run.dir.mkdir(parents=True, exist_ok=True)
        found = ckpt.latest(run.ckpt_dir) if cfg.get("resume") else None
        if found is not None:
            last, payload = found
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
        # a resumed run's training env continues its self-paced schedules where they were
        paced = None if single_world else (curricula_state(self.extra) or None)
        seed = int(self.cfg.seed) + seed_offset + self.frames
        return functools.partial(make_env, env_cfg, seed=seed, env_state=self.env_state or None,
                                 curricula=paced)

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
        if "modules" in p:  # (a stage that starts from other modules has none here)
            _load_named(self.modules, p["modules"], "module")
        if "optims" in p:  # their moments; the learning rates stay the ones the recipe
            rates = {k: [g["lr"] for g in o.param_groups] for k, o in self.optims.items()}
            _load_named(self.optims, p["optims"], "optimiser")
            for k, o in self.optims.items():  # set from the config (a stage may change them)
                for g, lr in zip(o.param_groups, rates[k]):
                    g["lr"] = lr
        ckpt.set_rng_state(p["rng"])
        if buffer is not None and p.get("buffer_dir"):
            folder = ckpt.buffer_folder(self.ckpt_dir, p["buffer_dir"])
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
        self._curricula = env_curricula(getattr(collector, "env", None))
        paced = paced_keys(OmegaConf.to_container(cfg.env, resolve=True))
        if paced and not self._curricula:
            warnings.warn(f"{', '.join(paced)} with collector={cfg.collector.name}: each "
                          "worker's env paces its own schedule, unlogged in metrics.csv, and a "
                          "resumed run restarts it; use collector=sync to track it",
                          stacklevel=2)
        return collector

    @property
    def restores_modules(self) -> bool:
        """Whether `track` will load the modules from a checkpoint (a resume): a recipe
        need not load `algo.pretrained` then."""
        return self._payload is not None and "modules" in self._payload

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
        for cur in self._curricula.values():  # where each self-paced schedule stands
            row.update(cur.metrics())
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
        if self.done and self.stage is not None:  # its milestone, before the stage's last save
            self._end_stage()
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
                total=int(self.root_cfg.total_frames), initial=int(row["frames"]),
                unit="frame", dynamic_ncols=True,
            )
        self._bar.n = int(row["frames"])
        stage = {} if self.stage is None else {"stage": self._stages[self.stage].name}
        last_eval = {} if math.isnan(self._last_eval) else {"eval": f"{self._last_eval:.1f}"}
        self._bar.set_postfix(**stage, fps=f"{row['fps']:.0f}", ret=f"{self._recent_return:.1f}",
                              **last_eval)

    # ---- evaluation and checkpoints ----------------------------------------------------
    def evaluate(self) -> dict[str, float]:
        if self._eval_env is None:
            self._eval_env = self.make_env(seed_offset=1_000_003, single_world=True)
        result = evaluate_policy(
            self._eval_env, self.eval_policy, int(self.cfg.eval_episodes), _max_steps(self.cfg),
            seed=evaluation_seed(self.cfg.seed, self.frames),
        )
        self.metrics.log_eval({"frames": self.frames, **result})
        self._last_eval = result["eval_return"]
        log.info("frames %d: eval_return %.4g, eval_length %.4g%s", self.frames,
                 result["eval_return"], result["eval_length"],
                 "".join(f", {k} {result[k]:.4g}" for k in ("eval_seconds", "eval_distance")
                         if k in result))
        if result["eval_return"] > self.best_return:
            self.best_return = result["eval_return"]
            ckpt.save_file(self._payload_now(with_training_state=False), self.ckpt_dir / "best.pt")
        return result

    def _payload_now(self, with_training_state: bool = True) -> dict[str, Any]:
        if self._curricula:  # a resumed run continues each schedule where it is
            self.extra["curricula"] = {k: c.state_dict() for k, c in self._curricula.items()}
        payload: dict[str, Any] = {
            "loco_checkpoint": ckpt.FORMAT,
            "config": OmegaConf.to_container(self.root_cfg, resolve=True),
            "frames": self.frames,
            "updates": self.updates,
            "wall_time": self.wall_time,
            "best_return": self.best_return,
            "env_state": self.env_state,
            "modules": {k: m.state_dict() for k, m in self.modules.items()},
            "extra": self.extra,
        }
        if self.stage is not None:  # the config its modules were built with
            payload["stage_config"] = OmegaConf.to_container(self.cfg, resolve=True)
            self.extra["run_stage"] = self.stage
        if with_training_state:
            payload["optims"] = {k: o.state_dict() for k, o in self.optims.items()}
            payload["rng"] = ckpt.rng_state()
        return payload

    # ---- stages (`loco.loop.stages`) ---------------------------------------------------
    def begin_stage(self, k: int) -> DictConfig:
        """Make stage ``k``'s config the one in force; at its first frame, hand on what its
        ``start``, ``replay`` and ``curricula`` keep from the checkpoint the previous stage
        ended with (read from disk, so that a stage begun after a kill starts the same)."""
        st, (first, _) = self._stages[k], stage_bounds(self._stages)[k]
        self.cfg, self.stage, self.stage_start = stage_config(self.root_cfg, k, self.dir), k, first
        if self._eval_env is not None:  # the stage may evaluate in another env
            self._eval_env.close()
            self._eval_env = None
        if self.frames != first or k == 0:
            return self.cfg  # inside the stage (resumed): its checkpoint holds all of it
        self.best_return = -math.inf  # best.pt: the best of this stage's evaluations
        last = self.ckpt_dir / "last.pt"
        p = self._payload if self._payload is not None else ckpt.load_file(last)
        start = str(st.get("start", "continue"))
        if start != "continue":
            p.pop("optims", None)
            if "pretrained" in self.cfg.algo:  # the recipe loads them, matching by name
                p.pop("modules", None)
        if str(st.get("replay", "keep")) == "empty":
            p.pop("buffer_dir", None)
        elif not p.get("buffer_dir") and _buffer_mode(self.root_cfg) == "never":
            warnings.warn(f"stages[{k}].replay=keep with checkpoint.buffer=false: no buffer "
                          "was saved to hand on; the stage starts with an empty one",
                          stacklevel=2)
        if str(st.get("curricula", "reset")) == "reset":
            self.extra.pop("curricula", None)
            p.get("extra", {}).pop("curricula", None)
        self._payload = p
        return self.cfg

    def _end_stage(self) -> None:
        """The stage's milestone (`stages.csv`) and its modules (``stage_<k>_<name>.pt``)."""
        k = self.stage
        st = self._stages[k]
        episodes = int(st.get("milestone_episodes") or self.cfg.eval_episodes)
        if self._eval_env is None:
            self._eval_env = self.make_env(seed_offset=1_000_003, single_world=True)
        result = evaluate_policy(self._eval_env, self.eval_policy, episodes,
                                 _max_steps(self.cfg),
                                 seed=evaluation_seed(self.cfg.seed, self.frames))
        table = CsvTable(self.dir / "stages.csv")
        table.drop_rows("stage", str(st.name))  # a stage redone after a kill replaces its row
        table.append({"stage": str(st.name), "index": k, "frames": self.frames,
                      "episodes": episodes, **result})
        ckpt.save_file(self._payload_now(with_training_state=False),
                       snapshot_path(self.dir, k, st))
        log.info("stage %s done at frame %d: %s", st.name, self.frames,
                 " ".join(f"{n}={v:.4g}" for n, v in result.items()))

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
        ckpt.save_file(payload, path, keep_previous=True)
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


def _load_named(targets: Mapping[str, Any], states: Mapping[str, Any], what: str) -> None:
    missing = sorted(set(targets) - set(states))
    if missing:
        raise KeyError(
            f"checkpoint has no {what} state for {missing}; it comes from another recipe."
        )
    for name, target in targets.items():
        kept = _step_implementation(target)
        target.load_state_dict(states[name])
        for group, flags in zip(getattr(target, "param_groups", []), kept):
            group.update(flags)


# how an optimiser steps (not what it learnt): a checkpoint keeps the flags it was saved
# with, so an older run resumed would otherwise step with its old implementation
_IMPLEMENTATION = ("fused", "foreach")


def _step_implementation(target: Any) -> list[dict[str, Any]]:
    return [{k: g[k] for k in _IMPLEMENTATION if k in g}
            for g in getattr(target, "param_groups", [])]


def _max_steps(cfg: DictConfig) -> int:
    """Steps an evaluation episode may last: the evaluation env's episode length (its
    `eval_env` overrides included)."""
    env = eval_env_config(OmegaConf.to_container(cfg.env, resolve=True), cfg)
    return int(env.get("max_episode_steps") or 100_000)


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
    keys too: `+eval_env.imitation.max_error=null` leaves the other imitation keys), and
    what only training uses dropped (`loco.envs.curriculum.for_evaluation`: evaluations
    measure at fixed settings)."""
    out = dict(env_cfg)
    if "num_worlds" in out:
        out["num_worlds"] = 1
    extra = cfg.get("eval_env") or {}
    return for_evaluation(OmegaConf.to_container(OmegaConf.merge(out, extra), resolve=True))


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


def run_recipe(cfg: DictConfig) -> Run:
    """Open the run folder Hydra chose and hand it to `algo.recipe`'s `train(cfg, run)`.

    Ctrl-C saves a checkpoint where it lands; SIGTERM lets the current batch finish first."""
    from hydra.core.hydra_config import HydraConfig

    recipe = import_object(cfg.algo.recipe)
    run = Run.open(cfg, Path(HydraConfig.get().runtime.output_dir))
    return train_run(recipe, run)


def train_run(recipe: Any, run: Run) -> Run:
    """Train ``run`` with ``recipe`` (a module with ``train(cfg, run)``): once, or stage by
    stage from the one its frames are in. A resumed run that is finished says so and how to
    extend it instead of training; the run folder is named at the start and the end."""
    if run._payload is not None and is_finished(recipe, run):
        total = int(run.root_cfg.total_frames)
        log.info("run %s is finished (%d of total_frames=%d); to train on, resume it with a "
                 "larger total: python -m loco.train resume=%s total_frames=<frames>",
                 run.dir, run.frames, total, run.dir)
        run.close()
        return run
    log.info("run folder: %s (%s at frame %d of %d)", run.dir,
             "resumed" if run._payload is not None else "started", run.frames,
             int(run.root_cfg.total_frames))
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM,
                                 lambda *_: setattr(run, "stop_requested", True))
    try:
        with logging_redirect_tqdm():  # log lines above the progress bar, not through it
            if not run._stages:
                recipe.train(run.cfg, run)
            for k in range(stage_at(run._stages, run.frames), len(run._stages)):
                recipe.train(run.begin_stage(k), run)
    except KeyboardInterrupt:
        path = run.save(final=True)
        run.close()
        log.info("stopped at frame %d; checkpoint %s; continue with "
                 "`python -m loco.train resume=%s`", run.frames, path, run.dir)
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        run.close()
    log.info("done: %d frames in %.0f s; run folder %s; evaluate it with "
             "`python -m loco.evaluate run=%s`", run.frames, run.wall_time, run.dir, run.dir)
    return run


def is_finished(recipe: Any, run: Run) -> bool:
    """Whether ``run`` has nothing left to train: its frames reached total_frames, and the
    recipe's own `finished(run)` agrees where it has one (e.g. a stage's milestone pending)."""
    if run.frames < int(run.root_cfg.total_frames):
        return False
    finished = getattr(recipe, "finished", None)
    return bool(finished(run)) if callable(finished) else True
