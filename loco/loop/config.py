"""Config helpers: Hydra resolvers, the list of algorithms, resume-time config checks."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig, OmegaConf

from loco.paths import conf_dir

if TYPE_CHECKING:
    import torch

# Keys a resumed run may change; everything else must match the run it continues.
RESUMABLE_KEYS = (
    "resume",
    "total_frames",
    "device",
    "eval_every",
    "eval_episodes",
    "eval_env",
    "checkpoint_every",
    "checkpoint",
    "logger",
    "progress",
    "num_threads",
)


class ConfigMismatchError(ValueError):
    """A checkpoint or run folder was made with a config that differs from the current one."""


class ConfigValueError(ValueError):
    """A config value of the wrong type or out of range (the message names the key)."""


# Top-level keys that must be whole numbers (>= 0), with an example for the message.
INT_KEYS = {"total_frames": 1_000_000, "frames_per_batch": 1000, "eval_every": 10_000,
            "eval_episodes": 5, "checkpoint_every": 10_000, "seed": 0}


def check_values(cfg: DictConfig) -> None:
    """The run keys' types and their one relation: whole numbers where counted, and
    `frames_per_batch` a multiple of `env.num_worlds` (a batch is whole steps of every
    world; otherwise the run's frame counts drift from the ones asked for)."""
    for key, example in INT_KEYS.items():
        value = cfg.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigValueError(f"{key}={value!r}: not a whole number >= 0; e.g. "
                                   f"{key}={example}")
    worlds = (cfg.get("env") or {}).get("num_worlds")
    batch = cfg.get("frames_per_batch")
    if isinstance(worlds, int) and worlds > 0 and isinstance(batch, int) and batch % worlds:
        lower, upper = batch - batch % worlds, batch - batch % worlds + worlds
        raise ConfigValueError(
            f"frames_per_batch={batch} is not a multiple of env.num_worlds={worlds}; use "
            f"frames_per_batch={lower or upper} or {upper}")


def register_resolvers() -> None:
    """`${loco_run_dir:resume,default}`: a resumed run writes into the folder it continues;
    and the env schemas Hydra composes `env=<name>` onto (`loco.envs.config`)."""
    from loco.envs.config import register

    register()
    if not OmegaConf.has_resolver("loco_run_dir"):
        OmegaConf.register_new_resolver(
            "loco_run_dir", lambda resume, default: str(resume) if resume else default
        )


def compose_config(*overrides: str) -> DictConfig:
    """conf/config.yaml composed with `overrides` in this process, as `python -m loco.train`
    composes it (for scripts, notebooks and tests)."""
    from hydra import compose, initialize_config_dir

    register_resolvers()
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def available_algos() -> list[str]:
    """Algorithm names, one per file in conf/algo/."""
    return sorted(p.stem for p in (conf_dir() / "algo").glob("*.yaml"))


def resolve_device(name: str) -> torch.device:
    """`auto` picks CUDA when available; anything else is passed to torch.device."""
    import torch

    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device={name!r} but CUDA is not available here; use device=cpu or auto.")
    return device


def flatten(cfg: DictConfig | dict, prefix: str = "") -> dict[str, Any]:
    """Dotted key -> leaf value, for diffing two configs."""
    data = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else cfg
    out: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            out.update(flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


def _stages_kept(old: Any, new: Any, frames: int | None) -> bool:
    """`new` keeps every stage of `old` that has started by `frames` (all of them when
    `frames` is unknown): later stages may be changed, dropped or added."""
    if not (isinstance(old, list) and isinstance(new, list)):
        return False
    started, start = len(old), 0
    if frames is not None:
        started = 0
        for st in old:
            if start >= frames:
                break
            started, start = started + 1, start + int(st.get("frames", 0))
    return len(new) >= started and new[:started] == old[:started]


def config_diff(old: DictConfig | dict, new: DictConfig | dict,
                frames: int | None = None) -> list[str]:
    """Human-readable differences between two configs, ignoring RESUMABLE_KEYS and changes
    to `algo.stages` that have not started by `frames` (the checkpoint's)."""

    def keep(key: str) -> bool:
        return not any(key == k or key.startswith(k + ".") for k in RESUMABLE_KEYS)

    a, b = flatten(old), flatten(new)
    known = schema_defaults(new)
    lines = []
    for key in sorted(set(a) | set(b)):
        if key in ("algo.stages", "stages") and _stages_kept(a.get(key), b.get(key), frames):
            continue  # a staged run may go on with other stages after the ones it has run
        if key not in a and (b.get(key) in (None, 0, False, [], {})
                             or (key in known and b.get(key) == known[key])):
            continue  # a key added since the run started, at its off (or schema) default
        if keep(key) and a.get(key, "<missing>") != b.get(key, "<missing>"):
            lines.append(f"{key}: {a.get(key, '<missing>')!r} -> {b.get(key, '<missing>')!r}")
    return lines


def schema_defaults(cfg: DictConfig | dict) -> dict[str, Any]:
    """Dotted key -> default of every env key of `cfg`'s task (`loco.envs.config`), so a
    config written before a key existed compares equal to one that has it at its default."""
    from loco.envs.config import SCHEMAS, defaults

    env = cfg.get("env") if isinstance(cfg, dict | DictConfig) else None
    schema = SCHEMAS.get(str(env.get("task"))) if env else None
    return defaults(schema, "env.") if schema else {}


def check_same_config(old: DictConfig | dict, new: DictConfig | dict, what: str,
                      frames: int | None = None) -> None:
    """Raise ConfigMismatchError naming every differing key."""
    diff = config_diff(old, new, frames)
    if diff:
        raise ConfigMismatchError(
            f"{what} was made with a different config; differing keys:\n  "
            + "\n  ".join(diff)
            + "\nStart a new run, or resume with the original settings "
            f"(only {', '.join(RESUMABLE_KEYS[1:])} may change)."
        )


def _task_overrides() -> list[str]:
    try:
        from hydra.core.hydra_config import HydraConfig

        return list(HydraConfig.get().overrides.task)
    except Exception:  # not running under Hydra
        return []


def _checkpoint_frames(run_dir: Path) -> int | None:
    """Frames of the run folder's last checkpoint (None without one); tensors memory-mapped,
    not read, since the run loads the checkpoint again to resume."""
    from loco.loop.checkpoint import latest

    found = latest(run_dir / "checkpoints", mmap=True)
    return None if found is None else int(found[1]["frames"])


def top_key(override: str) -> str:
    """The top-level key a command-line override sets (`+env.x=1` -> `env`)."""
    return override.lstrip("+~").split("=")[0].split(".")[0]


def fixed_on_resume(keys: Any) -> list[str]:
    """The keys among `keys` (top-level) that a resumed run may not change."""
    return sorted(k for k in set(keys) if k not in RESUMABLE_KEYS)


def prepare_config(cfg: DictConfig) -> DictConfig:
    """Return the config a run uses; on resume, the saved one (checked against overrides)."""
    if not cfg.get("resume"):
        if "algo" not in cfg:
            raise SystemExit("loco.train: no algorithm chosen; pass +algo=<name>.")
        check_values(cfg)
        return cfg
    run_dir = Path(cfg.resume)
    saved_path = run_dir / "config.yaml"
    if not saved_path.is_file():
        raise FileNotFoundError(
            f"resume={run_dir}: no config.yaml there, so it is not a loco run folder. "
            "Pass the folder a previous `python -m loco.train` wrote (see its runs/ path)."
        )
    saved = OmegaConf.load(saved_path)
    if "algo" in cfg:
        check_same_config(saved, cfg, f"run folder {run_dir}", _checkpoint_frames(run_dir))
        merged = cfg
    else:
        # Only the keys typed on this command line apply on top of the saved config.
        keys = {top_key(o) for o in _task_overrides()}
        bad = fixed_on_resume(keys)
        if bad:
            raise ConfigMismatchError(
                f"on resume only {', '.join(RESUMABLE_KEYS)} may change; got {bad}. "
                "Start a new run to change them."
            )
        merged = saved
        for key in keys:
            merged[key] = cfg[key]
    merged.resume = str(run_dir)
    check_values(merged)
    return merged
