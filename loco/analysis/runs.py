"""Load run folders and sweeps into tidy pandas DataFrames.

Every table has a `run` column (the run folder's path relative to the folder that was
loaded, or its name for a single run) and, by default, the run's config values flattened
to dotted columns (`seed`, `algo.name`, `env.id`, ...), so runs of a sweep can be grouped
by any hyperparameter without reading YAML. Files and what writes them are described in
README "Where results go"; a folder that is not a run, or lacks the file a loader needs,
raises `RunFolderError` naming the folder, the file and what produces it.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

PathLike = str | Path
ConfigCols = bool | Sequence[str]

# What writes each file: quoted in errors so the reader knows how to get it.
PRODUCERS = {
    "config.yaml": "`python -m loco.train` (the resolved config of a run)",
    "metrics.csv": "`python -m loco.train` (one row per collector batch)",
    "eval.csv": "training with eval_every > 0 (deterministic evaluations during training)",
    "evaluation.csv": "`python -m loco.evaluate run=<run dir>`",
    "milestones.csv": "a staged recipe's milestone evaluations (`+algo=ddpg_coord`, "
    "algo.stages; loco.loop.milestones.milestone_report)",
    "milestones": "a staged recipe's milestone evaluations (`+algo=ddpg_coord`, "
    "algo.stages; loco.loop.milestones.milestone_report)",
    "participants.csv": "`+algo=aip env=exosuit` (paper 003: one row per participant)",
    "sessions.csv": "`+algo=aip env=exosuit` (paper 003: one row per online session)",
    "env_info.json": "`python -m loco.train` when the run builds its env "
    "(loco.loop.env_info; runs made before it was added lack it)",
}


class RunFolderError(FileNotFoundError):
    """A folder is not a run/sweep folder, or lacks the file a function needs."""


def _missing(folder: Path, name: str, extra: str = "") -> RunFolderError:
    return RunFolderError(
        f"{folder} has no {name}{extra}; it is written by {PRODUCERS.get(name, 'loco')}."
    )


# ---- finding runs ----------------------------------------------------------------------
def is_run(path: PathLike) -> bool:
    """A run folder is one with a config.yaml (written when the run opens)."""
    return (Path(path) / "config.yaml").is_file()


def find_runs(path: PathLike) -> dict[str, Path]:
    """`{run name: folder}` for one run folder or every run folder below a sweep folder
    (Hydra multirun: `<sweep>/<job>/config.yaml`; `.hydra/` folders are not runs)."""
    root = Path(path)
    if not root.is_dir():
        raise RunFolderError(f"{root} is not a folder (expected a run or sweep folder).")
    if is_run(root):
        return {root.name: root}
    runs = sorted(
        p.parent for p in root.rglob("config.yaml")
        if ".hydra" not in p.relative_to(root).parts
    )
    if not runs:
        raise RunFolderError(
            f"{root} is not a run folder (no config.yaml) and has no run folders below it; "
            f"config.yaml is written by {PRODUCERS['config.yaml']}."
        )
    return {p.relative_to(root).as_posix(): p for p in runs}


def _one_run(path: PathLike) -> Path:
    runs = find_runs(path)
    if len(runs) != 1:
        raise RunFolderError(
            f"{path} holds {len(runs)} runs ({', '.join(list(runs)[:5])}...); pass one of them."
        )
    return next(iter(runs.values()))


# ---- config ----------------------------------------------------------------------------
def _flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{name}."))
        elif isinstance(value, (list, tuple)):
            out[name] = str(value)  # hashable, so sweeps can group by it
        else:
            out[name] = value
    return out


def load_config(path: PathLike) -> dict[str, Any]:
    """A run's config.yaml flattened to `{dotted key: value}` (lists as strings)."""
    from omegaconf import OmegaConf

    folder = Path(path)
    if not is_run(folder):
        raise _missing(folder, "config.yaml", " (not a run folder)")
    tree = OmegaConf.to_container(OmegaConf.load(folder / "config.yaml"), resolve=False)
    return _flatten(tree)  # type: ignore[arg-type]


def config_table(path: PathLike) -> pd.DataFrame:
    """One row per run with every config value as a column (see `load_config`)."""
    return pd.DataFrame([{"run": n, **load_config(p)} for n, p in find_runs(path).items()])


def _with_config(df: pd.DataFrame, folder: Path, config: ConfigCols) -> pd.DataFrame:
    if config is False:
        return df
    values = load_config(folder)
    if config is not True:
        unknown = [k for k in config if k not in values]
        if unknown:
            raise KeyError(f"{folder}/config.yaml has no key(s) {unknown}.")
        values = {k: values[k] for k in config}
    for key, value in values.items():
        column = key if key not in df.columns else f"config.{key}"
        df[column] = value
    return df


def load_env_info(path: PathLike) -> dict[str, Any]:
    """A run's `env_info.json` (`loco.loop.env_info`): action (muscle) names, observation
    groups and sizes, reward term names, control_dt."""
    import json

    folder = _one_run(path) if not is_run(path) else Path(path)
    file = folder / "env_info.json"
    if not file.is_file():
        raise _missing(folder, "env_info.json")
    return json.loads(file.read_text())


def action_names(path: PathLike) -> list[str] | None:
    """The run's action names from env_info.json, None when the run has none."""
    if not is_run(path):
        return None
    try:
        return list(load_env_info(path)["action_names"])
    except (RunFolderError, KeyError, TypeError):
        return None


# ---- CSV tables ------------------------------------------------------------------------
def _load_csv(path: PathLike, name: str, config: ConfigCols) -> pd.DataFrame:
    """Concatenate `<run>/<name>` over the runs under `path`; runs of a sweep that lack
    it are skipped with a warning, a single run (or all of them) lacking it is an error."""
    runs = find_runs(path)
    frames, lacking = [], []
    for run, folder in runs.items():
        file = folder / name
        if not file.is_file():
            lacking.append(folder)
            continue
        df = pd.read_csv(file)
        df.insert(0, "run", run)
        frames.append(_with_config(df, folder, config))
    if not frames:
        where = lacking[0] if len(lacking) == 1 else f"{path} (none of its {len(lacking)} runs)"
        raise _missing(Path(where), name)
    if lacking:
        warnings.warn(f"skipped {len(lacking)} run(s) without {name}: "
                      f"{', '.join(str(p) for p in lacking)}", stacklevel=3)
    return pd.concat(frames, ignore_index=True)


def load_metrics(path: PathLike, config: ConfigCols = True) -> pd.DataFrame:
    """metrics.csv of every run: one row per collector batch (frames, updates, wall_time,
    fps, episode_return/length, `term_<name>` episode rewards, loss terms)."""
    return _load_csv(path, "metrics.csv", config)


def load_eval(path: PathLike, config: ConfigCols = True) -> pd.DataFrame:
    """eval.csv of every run: deterministic evaluations during training (eval_return...),
    with the training wall_time at that frame count from metrics.csv when it is there (an
    evaluation runs right after the batch that reached its frames), so evaluations can be
    plotted against wall time too."""
    df = _load_csv(path, "eval.csv", config)
    clocks = []
    for run, folder in find_runs(path).items():
        if (folder / "metrics.csv").is_file():
            m = pd.read_csv(folder / "metrics.csv", usecols=["frames", "wall_time"])
            clocks.append(m.assign(run=run))
    if clocks and "wall_time" not in df.columns:
        df = df.merge(pd.concat(clocks).drop_duplicates(["run", "frames"]),
                      on=["run", "frames"], how="left")
    return df


def load_evaluation(path: PathLike, config: ConfigCols = True) -> pd.DataFrame:
    """evaluation.csv of every run: rows written by `python -m loco.evaluate`."""
    return _load_csv(path, "evaluation.csv", config)


def load_milestones(path: PathLike, config: ConfigCols = True) -> pd.DataFrame:
    """milestones.csv of every run: episode-length summary of each milestone (paper 004)."""
    return _load_csv(path, "milestones.csv", config)


def term_columns(df: pd.DataFrame) -> list[str]:
    """The per-reward-term episode columns (`term_<name>`) of a metrics table."""
    return [c for c in df.columns if c.startswith("term_")]


def load_terms(path: PathLike, config: ConfigCols = ("seed",)) -> pd.DataFrame:
    """Per-term episode rewards in long form: run, frames, wall_time, term, value (rows of
    batches in which no episode ended are dropped)."""
    metrics = load_metrics(path, config)
    terms = term_columns(metrics)
    if not terms:
        raise RunFolderError(
            f"{path}: metrics.csv has no term_<name> columns; per-term episode rewards are "
            "logged by the loco tasks (env=stand, walk, walk_planar, amputee_walk...), "
            "not by env=gym."
        )
    keep = {"run", "frames", "wall_time", "updates"}
    if not isinstance(config, bool):
        keep |= set(config)
    ids = [c for c in metrics.columns if c in keep]
    long = metrics.melt(id_vars=ids, value_vars=terms, var_name="term", value_name="value")
    long["term"] = long["term"].str.removeprefix("term_")
    return long.dropna(subset=["value"]).reset_index(drop=True)


# ---- milestone traces ------------------------------------------------------------------
@dataclass
class MilestoneTraces:
    """One milestone's test episodes (`milestones/<name>.npz`): `lengths` [episodes] and
    `actions` [episodes, max_steps, n_actions], NaN after each episode's end; `names`:
    the action (muscle) names from the run's env_info.json when it has one."""

    name: str
    lengths: np.ndarray
    actions: np.ndarray
    names: list[str] | None = None

    def episode(self, i: int) -> np.ndarray:
        """Episode i's excitations [steps, n_actions], without the NaN padding."""
        return self.actions[i, : int(self.lengths[i])]


def milestone_names(path: PathLike) -> list[str]:
    """Names of a run's milestones, in the order they were reached."""
    folder = _one_run(path) if not is_run(path) else Path(path)
    npz = sorted((folder / "milestones").glob("*.npz"))
    if not npz:
        raise _missing(folder, "milestones", "/<name>.npz")
    return [p.stem for p in npz]


def load_milestone_traces(path: PathLike, name: str | None = None) -> MilestoneTraces:
    """A milestone's traces: `path` is an .npz file, or a run folder with `name` (default:
    its last milestone)."""
    file, folder = Path(path), None
    if file.suffix != ".npz":
        folder = file if is_run(file) else _one_run(file)
        name = name or milestone_names(folder)[-1]
        file = folder / "milestones" / f"{name}.npz"
        if not file.is_file():
            raise _missing(folder, "milestones", f"/{name}.npz (has: "
                           f"{', '.join(milestone_names(folder))})")
    elif not file.is_file():
        raise RunFolderError(f"{file} does not exist; it is written by {PRODUCERS['milestones']}.")
    with np.load(file) as data:
        for key in ("lengths", "actions"):
            if key not in data:
                raise RunFolderError(f"{file} has no '{key}' array; it was not written by "
                                     "loco.loop.milestones.milestone_report.")
        actions = data["actions"].astype(float)
        if folder is None and is_run(file.parent.parent):  # <run>/milestones/<name>.npz
            folder = file.parent.parent
        names = action_names(folder) if folder is not None else None
        if names is not None and len(names) != actions.shape[-1]:
            names = None
        return MilestoneTraces(file.stem, data["lengths"].astype(float), actions, names)


def episode_lengths(path: PathLike, config: ConfigCols = ("seed",)) -> pd.DataFrame:
    """Every milestone test episode's length, tidy: run, milestone, episode, length."""
    rows: list[pd.DataFrame] = []
    lacking: list[Path] = []
    for run, folder in find_runs(path).items():
        try:
            names = milestone_names(folder)
        except RunFolderError:
            lacking.append(folder)
            continue
        for name in names:
            lengths = load_milestone_traces(folder / "milestones" / f"{name}.npz").lengths
            df = pd.DataFrame({"run": run, "milestone": name,
                               "episode": np.arange(len(lengths)), "length": lengths})
            rows.append(_with_config(df, folder, config))
    if not rows:
        raise _missing(lacking[0] if len(lacking) == 1 else Path(path), "milestones",
                       "/<name>.npz")
    return pd.concat(rows, ignore_index=True)


def runs_of(df: pd.DataFrame) -> Iterable[tuple[str, pd.DataFrame]]:
    """(run, rows) pairs of a tidy table, in order of appearance."""
    return df.groupby("run", sort=False)
