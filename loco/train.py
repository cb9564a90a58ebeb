"""Hydra entry point: `python -m loco.train +algo=<name> [overrides]`.

Chooses the recipe named by `algo.recipe` and hands it the run. No algorithm logic here.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

from loco.errors import RunStopped, StopRequested
from loco.loop.config import available_algos, prepare_config, register_resolvers
from loco.paths import conf_dir

register_resolvers()


def _no_algo_message() -> str:
    algos = ", ".join(available_algos())
    return (
        "loco.train: no algorithm chosen. Pick one with +algo=<name>, e.g. "
        f"`python -m loco.train +algo=sac env=gym env.id=Pendulum-v1`. Available: {algos}."
    )


def _user_errors() -> tuple[type[BaseException], ...]:
    """Errors a user's input causes (each message names the key or file and the fix)."""
    from loco.envs.body import BodySpecError
    from loco.loop.checkpoint import CheckpointError
    from loco.loop.config import ConfigMismatchError, ConfigValueError

    return (ConfigValueError, ConfigMismatchError, BodySpecError, CheckpointError)


def _drop_fresh_folder(cfg: DictConfig) -> None:
    """Remove the folder Hydra made for a run that failed before writing anything of its own
    (a bad input leaves no run folder behind)."""
    from hydra.core.hydra_config import HydraConfig

    if cfg.get("resume"):
        return
    out = Path(HydraConfig.get().runtime.output_dir)
    metrics = out / "metrics.csv"
    trained = (out / "checkpoints").exists() or (
        metrics.is_file() and len(metrics.read_text().splitlines()) > 1)
    if out.is_dir() and not trained:
        shutil.rmtree(out, ignore_errors=True)


@hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")
def _main(cfg: DictConfig) -> float:
    """Train; returns the run's best evaluation return (the objective a Hydra sweeper such
    as Optuna maximises; -inf when the run made no evaluation)."""
    from loco.loop.run import run_recipe

    if "algo" not in cfg and not cfg.get("resume"):
        raise SystemExit(_no_algo_message())
    try:
        cfg = prepare_config(cfg)
        return float(run_recipe(cfg).best_return)
    except _user_errors() as e:
        _drop_fresh_folder(cfg)
        print(f"loco.train: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    except RunStopped as e:  # an env or recipe ended the run on purpose, saying why
        print(f"loco.train: {e}", file=sys.stderr)
        raise SystemExit(1) from None


def _check_resume(args: list[str]) -> str | None:
    """Before Hydra makes any folder: `resume=` must name a run folder, and without `+algo=`
    only the resumable keys may change. Returns the problem, or None."""
    from loco.loop.config import RESUMABLE_KEYS, fixed_on_resume, top_key

    values = dict(a.split("=", 1) for a in args if "=" in a and not a.startswith("-"))
    run = values.get("resume")
    if run is None or run in ("null", "None", ""):
        return None
    if not (Path(run) / "config.yaml").is_file():
        return (f"resume={run}: no config.yaml there, so it is not a loco run folder; pass "
                "the folder a previous `python -m loco.train` printed as its run folder")
    if any(k.lstrip("+~") in ("algo", "experiment") for k in values):
        return None  # the whole config again, checked against the saved one
    bad = fixed_on_resume({top_key(k) for k in values} - {"hydra"})
    if bad:
        typed = " ".join(a for a in args if top_key(a) in bad)
        return (f"resume={run} {typed}: on resume only {', '.join(RESUMABLE_KEYS)} may "
                "change; start a new run (without resume=) to change the others")
    return None


def _check_groups(args: list[str]) -> str | None:
    """Before Hydra: each `group=option` (`+algo=`, `env=`, `+experiment=`, a sweep's
    comma list) names a file in conf/<group>/ (`hydra/...` groups are left to Hydra, whose
    plugins bring their own options). Returns the problem, or None."""
    for a in args:
        if "=" not in a or a.startswith(("-", "~")):
            continue
        key, value = a.split("=", 1)
        group = key.lstrip("+").split("@")[0]
        folder = conf_dir() / group
        if group.startswith("hydra") or not folder.is_dir() \
                or any(c in value for c in "()[]{}$*"):
            continue
        options = sorted(p.stem for p in folder.glob("*.yaml"))
        for option in value.split(","):
            if option not in options and option != "null":
                return (f"{key}={option}: there is no conf/{group}/{option}.yaml; choose "
                        f"one of {', '.join(options)}")
    return None


def main() -> None:
    """Fail fast, before Hydra makes a run folder, when no algorithm is named."""
    args = sys.argv[1:]
    named = any(a.split("=")[0].lstrip("+~") in ("algo", "experiment", "resume") for a in args)
    asks_hydra = any(a.startswith("-") for a in args)
    if not named and not asks_hydra:
        print(_no_algo_message(), file=sys.stderr)
        raise SystemExit(2)
    problem = _check_groups(args) or (None if asks_hydra else _check_resume(args))
    if problem:
        print(f"loco.train: {problem}", file=sys.stderr)
        raise SystemExit(2)
    try:
        _main()
    except StopRequested:  # SIGTERM: the run saved and said how to resume; no traceback
        raise SystemExit(143) from None
    except KeyboardInterrupt:  # Ctrl-C: the same
        raise SystemExit(130) from None


if __name__ == "__main__":
    main()
