"""`python -m loco.evaluate run=<run dir> [episodes=N] [checkpoint=best|last] [device=cpu]
[out=<csv>] [video=true] [video_steps=N] [video_fps=F]`.

Rebuilds the run's policy from its saved config, loads the best checkpoint (or the last
when no evaluation has produced one), runs deterministic episodes and writes
`evaluation.csv` (one row per call) into the run folder, or to `out` (e.g. to leave a
committed run folder as it is). With `video=true` it also rolls
out one deterministic episode (`rollouts/video.npz`, `loco.analysis.rollout`) and renders
it offscreen to `video.mp4` (`video.gif` without imageio-ffmpeg) with the muscles coloured
by excitation (`loco.analysis.video`; headless: `MUJOCO_GL=egl`, README "Analysis").
"""

from __future__ import annotations

import inspect
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from loco.imports import import_object
from loco.loop.checkpoint import load_file
from loco.loop.config import check_same_config, resolve_device
from loco.loop.evaluation import evaluate_policy
from loco.loop.metrics import CsvTable

USAGE = ("usage: python -m loco.evaluate run=<run dir> [episodes=N] [checkpoint=best|last] "
         "[device=cpu] [out=<csv>] [video=true] [video_steps=N] [video_fps=F]")
ARGS = {"run", "episodes", "checkpoint", "device", "out", "video", "video_steps", "video_fps"}


@dataclass
class LoadedPolicy:
    """A run's config, checkpoint payload and rebuilt modules with their eval policy."""

    cfg: DictConfig
    checkpoint: str
    payload: dict[str, Any]
    modules: dict[str, Any]
    policy: Any

    def make_env(self, seed_offset: int = 2_000_003, single_world: bool = False,
                 **env_overrides: Any):
        """The run's env (with the checkpoint's transform state), `env_overrides` applied
        to its config; `single_world`: the env of training's evaluations (one world of a
        batched env, as a rollout of N worlds stops at the first fall and sums the worlds'
        rewards, and the run's `eval_env` overrides)."""
        from loco.envs import make_env
        from loco.loop.run import eval_env_config

        env_cfg = OmegaConf.to_container(self.cfg.env, resolve=True)
        if single_world:
            env_cfg = eval_env_config(env_cfg, self.cfg)
        env_cfg.update(env_overrides)
        return make_env(env_cfg, seed=int(self.cfg.seed) + seed_offset,
                        env_state=self.payload["env_state"])


def load_policy(run: str | Path, checkpoint: str = "auto", device: str = "cpu"
                ) -> LoadedPolicy:
    """Rebuild a run folder's modules from `config.yaml` and load `checkpoints/<checkpoint>.pt`
    (`auto`: best.pt when there is one, else last.pt; `frames_<N>`: a `checkpoint.snapshots`
    file)."""
    from loco.envs import make_env

    run_dir = Path(run)
    cfg_path = run_dir / "config.yaml"
    if not cfg_path.is_file():
        raise FileNotFoundError(f"{run_dir} has no config.yaml: not a loco run folder.")
    cfg = OmegaConf.load(cfg_path)
    ckpt_dir = run_dir / "checkpoints"
    if checkpoint == "auto":
        checkpoint = "best" if (ckpt_dir / "best.pt").is_file() else "last"
    if not (ckpt_dir / f"{checkpoint}.pt").is_file():
        have = sorted(f.stem for f in ckpt_dir.glob("*.pt"))
        raise ValueError(f"checkpoint={checkpoint!r}: {run_dir} has no checkpoints/"
                         f"{checkpoint}.pt; choose auto or one of {have}.")
    payload = load_file(ckpt_dir / f"{checkpoint}.pt")
    check_same_config(OmegaConf.create(payload["config"]), cfg, f"{checkpoint}.pt",
                      int(payload["frames"]))
    if payload.get("stage_config"):  # a staged run: the config of the stage it was taken in
        cfg = OmegaConf.create(payload["stage_config"])
    recipe = import_object(cfg.algo.recipe)
    env = make_env(cfg.env, seed=int(cfg.seed) + 2_000_003, env_state=payload["env_state"])
    stage = payload.get("extra", {}).get("stage")
    if stage is not None and "stage" in inspect.signature(recipe.build).parameters:
        modules = recipe.build(cfg, env, stage=int(stage))  # staged recipes: that stage's nets
    else:
        modules = recipe.build(cfg, env)
    env.close()
    for name, module in modules.items():
        module.load_state_dict(payload["modules"][name])
        module.to(resolve_device(device))
    if stage is not None and hasattr(recipe, "at_stage"):  # e.g. ddpg_coord's active policy
        recipe.at_stage(cfg, modules, int(stage))
    return LoadedPolicy(cfg, checkpoint, payload, modules, recipe.eval_policy(modules))


def evaluate_run(
    run: str | Path, episodes: int = 10, checkpoint: str = "auto", device: str = "cpu",
    out: str | Path | None = None,
) -> dict[str, Any]:
    """Evaluate a run folder's policy; returns the result and appends it to `out`
    (default `<run>/evaluation.csv`)."""
    loaded = load_policy(run, checkpoint, device)
    env = loaded.make_env(single_world=True)  # as training's evaluations
    result = evaluate_policy(
        env, loaded.policy, int(episodes),
        int(loaded.cfg.env.get("max_episode_steps") or 100_000),
    )
    env.close()
    row = {"frames": int(loaded.payload["frames"]), "checkpoint": loaded.checkpoint, **result}
    CsvTable(Path(out) if out else Path(run) / "evaluation.csv").append(row)
    return row


def _flag(value: Any) -> bool:
    return str(value).lower() in ("1", "true", "yes", "on")


def main(argv: list[str] | None = None) -> None:
    args = OmegaConf.from_cli(sys.argv[1:] if argv is None else argv)
    unknown = set(args) - ARGS
    if "run" not in args or unknown:
        raise SystemExit(f"{USAGE}\n(unknown arguments: {sorted(unknown)})" if unknown else USAGE)
    checkpoint, device = str(args.get("checkpoint", "auto")), str(args.get("device", "cpu"))
    row = evaluate_run(args.run, int(args.get("episodes", 10)), checkpoint, device,
                       args.get("out"))
    print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()))
    if _flag(args.get("video", False)):
        from loco.analysis.rollout import RunFolderError, record_rollout
        from loco.analysis.video import RenderError, render_rollout

        steps = args.get("video_steps")
        try:
            npz = record_rollout(args.run, name="video", checkpoint=checkpoint, device=device,
                                 max_steps=int(steps) if steps is not None else None)
            path = render_rollout(npz, Path(args.run) / "video.mp4",
                                  fps=float(args["video_fps"]) if "video_fps" in args else None)
        except (RunFolderError, RenderError) as e:
            raise SystemExit(f"video: {e}") from None
        print(f"video={path}")


if __name__ == "__main__":
    main()
