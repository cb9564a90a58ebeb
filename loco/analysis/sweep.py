"""Comparing the runs of a Hydra multirun sweep (`python -m loco.train -m ... key=a,b
seed=0,1`): which config keys were swept, and the final return of each swept value with its
spread over seeds (the table beside paper 000 Fig. 6-style learning curves, which are
`loco.analysis.plots.learning_curves(metrics, by=<key>)`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from loco.analysis import runs as R

PathLike = str | Path
NOT_SWEPT = ("seed", "resume", "hydra.")  # seeds are replicates, not a compared setting


def swept_keys(data: PathLike | pd.DataFrame, include_seed: bool = False) -> list[str]:
    """Config keys whose value differs between the runs (`config_table` columns), seeds
    left out unless `include_seed`."""
    table = R.config_table(data) if not isinstance(data, pd.DataFrame) else data
    keys = []
    for c in table.columns:
        if c == "run" or (not include_seed and c.startswith(NOT_SWEPT)):
            continue
        if table[c].astype(str).nunique() > 1:
            keys.append(c)
    return keys


def final_values(data: PathLike | pd.DataFrame, y: str = "episode_return", last: int = 5
                 ) -> pd.DataFrame:
    """Per run: the mean of `y` over its `last` logged (non-NaN) rows, with the run's
    config columns. `data`: a sweep folder (metrics.csv; `y="eval_return"` reads eval.csv)
    or a `load_metrics` / `load_eval` table."""
    if isinstance(data, pd.DataFrame):
        df = data
    else:
        df = R.load_eval(data) if y.startswith("eval_") else R.load_metrics(data)
    if y not in df.columns:
        raise KeyError(f"the table has no {y!r} column.")
    # config columns: constant within every run (metrics vary), besides the ones used here
    per_run = df.groupby("run", sort=False).nunique(dropna=False)
    config_cols = [c for c in per_run.columns if (per_run[c] <= 1).all()
                   and c not in (y, "frames")]
    rows = []
    for run, g in R.runs_of(df):
        v = g.sort_values("frames")[y].dropna()
        if len(v) == 0:
            continue
        first = g.iloc[0]
        config = {c: first[c] for c in config_cols}
        rows.append({"run": run, **config, "frames": int(g["frames"].max()),
                     f"final_{y}": float(v.tail(last).mean())})
    if not rows:
        raise ValueError(f"no run has a logged {y!r} (no episode ended?).")
    return pd.DataFrame(rows)


def final_table(data: PathLike | pd.DataFrame, by: str | Sequence[str] | None = None,
                y: str = "episode_return", last: int = 5) -> pd.DataFrame:
    """Per value of the swept key(s) `by` (default: every swept key, `swept_keys`): mean,
    std, min and max of the runs' final `y` (see `final_values`) and the seeds behind it."""
    finals = final_values(data, y, last)
    if by is None:
        by = swept_keys(finals.drop(columns=[f"final_{y}", "frames"]))
    by = [by] if isinstance(by, str) else list(by)
    missing = [b for b in by if b not in finals.columns]
    if missing:
        raise KeyError(f"no config column(s) {missing}; swept keys here: "
                       f"{swept_keys(finals)}")
    col = f"final_{y}"
    groups = finals.groupby(by, sort=True) if by else [((), finals)]
    rows = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        v = g[col].to_numpy(float)
        seeds = sorted(g["seed"].tolist()) if "seed" in g else []
        rows.append({**dict(zip(by, key)), "mean": float(v.mean()),
                     "std": float(v.std(ddof=1)) if len(v) > 1 else np.nan,
                     "min": float(v.min()), "max": float(v.max()), "runs": len(v),
                     "seeds": str(seeds)})
    return pd.DataFrame(rows)
