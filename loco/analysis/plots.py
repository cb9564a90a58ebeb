"""The papers' figures from run folders (matplotlib, imported lazily; Agg canvas, so they
work headless and never touch pyplot's global figure list).

Every function takes a tidy table from `loco.analysis.runs` (or a run/sweep folder, loaded
for you), returns a `matplotlib.figure.Figure`, and writes a PNG when `save=` is given.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from loco.analysis import runs as R

if TYPE_CHECKING:
    from matplotlib.figure import Figure

PathLike = str | Path
Table = pd.DataFrame | PathLike


def figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] | None = None,
           **kw: Any) -> tuple[Figure, Any]:
    """A Figure on an Agg canvas and its axes (no pyplot state, safe in loops/tests)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size or (4.5 * ncols, 3.2 * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _done(fig: Figure, save: PathLike | None) -> Figure:
    if save is not None:
        Path(save).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(save, dpi=120)
    return fig


def _need(df: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        have = [c for c in df.columns if "." not in c]  # data columns, not config ones
        raise KeyError(f"{what} has no column(s) {missing}; it has {have}.")


# ---- learning curves -------------------------------------------------------------------
def seed_band(df: pd.DataFrame, x: str, y: str, points: int = 200,
              smooth: int = 1) -> pd.DataFrame:
    """Mean and spread of `y` over the runs of `df` on a common `x` grid: each run is
    interpolated on the x range all runs cover (so a run that stopped early does not
    bias the tail). `smooth` > 1 first takes a rolling median over that many logged rows
    of each run (robust to single-batch outliers such as an unstable episode).
    Columns: x, mean, std, min, max, n (runs)."""
    curves = []
    for _, rows in R.runs_of(df):
        rows = rows[[x, y]].dropna().sort_values(x)
        if smooth > 1:
            rows = rows.assign(**{y: rows[y].rolling(smooth, min_periods=1).median()})
        if len(rows):
            curves.append((rows[x].to_numpy(float), rows[y].to_numpy(float)))
    if not curves:
        return pd.DataFrame(columns=[x, "mean", "std", "min", "max", "n"])
    lo, hi = max(c[0][0] for c in curves), min(c[0][-1] for c in curves)
    if hi <= lo:  # runs do not overlap (or one point each): plot the single longest run
        xs, ys = max(curves, key=lambda c: len(c[0]))
        grid, values = xs, ys[None]
    else:
        grid = np.linspace(lo, hi, points)
        values = np.stack([np.interp(grid, xs, ys) for xs, ys in curves])
    return pd.DataFrame({x: grid, "mean": values.mean(0), "std": values.std(0),
                         "min": values.min(0), "max": values.max(0), "n": len(values)})


def _groups(df: pd.DataFrame, by: str | None) -> list[tuple[str, pd.DataFrame]]:
    if by is None:
        return [("", df)]
    _need(df, [by], "the table")
    return [(f"{by}={k}", g) for k, g in df.groupby(by, sort=True)]


def _curve(ax: Any, df: pd.DataFrame, x: str, y: str, label: str, band: str,
           smooth: int = 1) -> None:
    stats = seed_band(df, x, y, smooth=smooth)
    line = ax.plot(stats[x], stats["mean"], label=f"{label} (n={int(stats['n'].max())})"
                   if len(stats) else label)[0]
    if len(stats) and stats["n"].max() > 1:
        low, high = ((stats["min"], stats["max"]) if band == "minmax"
                     else (stats["mean"] - stats["std"], stats["mean"] + stats["std"]))
        ax.fill_between(stats[x], low, high, color=line.get_color(), alpha=0.25, lw=0)


def learning_curves(data: Table, y: str = "episode_return",
                    xs: Sequence[str] = ("frames", "wall_time"), by: str | None = None,
                    band: str = "std", smooth: int = 1,
                    save: PathLike | None = None) -> Figure:
    """`y` vs frames and vs wall time (one panel each), mean over the runs of each `by`
    group (e.g. `algo.name`; seeds are the runs within a group) with a band of +-1 std
    (`band="std"`) or min-max (`"minmax"`) across seeds; `smooth`: see `seed_band`.
    `data`: `load_metrics` or `load_eval` output (`y="eval_return"`), or a run/sweep
    folder (metrics.csv)."""
    df = R.load_metrics(data) if not isinstance(data, pd.DataFrame) else data
    _need(df, ["run", y, *xs], "the metrics table")
    if df[y].notna().sum() == 0:
        raise ValueError(f"column {y!r} has no values (no episode ended in any batch?).")
    fig, axes = figure(1, len(xs))
    for ax, x in zip(axes[0], xs):
        for label, rows in _groups(df, by):
            _curve(ax, rows, x, y, label or "runs", band, smooth)
        ax.set_xlabel({"wall_time": "wall time (s)"}.get(x, x))
        ax.set_ylabel(y)
        ax.grid(alpha=0.3)
    axes[0][-1].legend(fontsize="small")
    return _done(fig, save)


def reward_term_curves(data: Table, x: str = "frames", terms: Sequence[str] | None = None,
                       by: str | None = None, ncols: int = 4, smooth: int = 1,
                       save: PathLike | None = None) -> Figure:
    """One panel per reward term: the mean episode reward of that term (`term_<name>` in
    metrics.csv) vs `x`, with seed bands (`smooth`: see `seed_band`); shows which terms
    the policy trades off."""
    df = R.load_metrics(data) if not isinstance(data, pd.DataFrame) else data
    names = list(terms) if terms is not None else [c[5:] for c in R.term_columns(df)]
    if not names:
        raise ValueError(
            "the metrics table has no term_<name> columns; per-term episode rewards are logged "
            "by the loco tasks (env=stand, walk, ...), not by env=gym."
        )
    _need(df, ["run", x, *[f"term_{n}" for n in names]], "the metrics table")
    ncols = min(ncols, len(names))
    nrows = -(-len(names) // ncols)
    fig, axes = figure(nrows, ncols, size=(3.2 * ncols, 2.4 * nrows))
    flat = axes.ravel()
    for ax, name in zip(flat, names):
        for label, rows in _groups(df, by):
            _curve(ax, rows, x, f"term_{name}", label or "runs", "std", smooth)
        ax.set_title(name, fontsize="small")
        ax.grid(alpha=0.3)
    for ax in flat[len(names):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(x)
    if by is not None:
        flat[0].legend(fontsize="x-small")
    return _done(fig, save)


# ---- muscle excitations ----------------------------------------------------------------
def _sides(names: Sequence[str]) -> list[tuple[str, list[int]]]:
    """Split muscles into right/left legs by a `_r`/`_l` suffix (OpenSim naming)."""
    right = [i for i, n in enumerate(names) if n.lower().endswith("_r")]
    left = [i for i, n in enumerate(names) if n.lower().endswith("_l")]
    if right and left:
        rest = [i for i in range(len(names)) if i not in right + left]
        return [("right leg", right), ("left leg", left)] + ([("other", rest)] if rest else [])
    return [("", list(range(len(names))))]


def excitation_heatmap(traces: R.MilestoneTraces | PathLike, episode: int = 0,
                       names: Sequence[str] | None = None, dt: float = 0.01,
                       trace_muscles: Sequence[int] | None = None,
                       save: PathLike | None = None) -> Figure:
    """Paper 004 Fig. 3 style: one test episode's muscle excitations as a heat map
    (muscle x time, 0-1) per leg, and traces of a few muscles below. `traces`: from
    `load_milestone_traces`, an .npz, or a run folder (its last milestone). `names`
    default to the run's actuator names (env_info.json); names ending `_r`/`_l` put the
    legs in separate panels."""
    if not isinstance(traces, R.MilestoneTraces):
        traces = R.load_milestone_traces(traces)
    if not 0 <= episode < len(traces.lengths):
        raise IndexError(f"episode {episode} out of range: {traces.name} has "
                         f"{len(traces.lengths)} episodes.")
    act = traces.episode(episode)
    n = act.shape[1]
    if names is None:  # the run's env_info.json (muscle names), else a0, a1, ...
        names = traces.names or [f"a{i}" for i in range(n)]
    names = list(names)
    if len(names) != n:
        raise ValueError(f"{len(names)} names for {n} actions in {traces.name}.")
    sides = _sides(names)
    t = np.arange(len(act)) * dt
    fig, axes = figure(len(sides) + 1, 1, size=(7.0, 1.2 + 0.12 * n + 2.2 * len(sides)))
    image = None
    for ax, (side, idx) in zip(axes[:, 0], sides):
        image = ax.imshow(act[:, idx].T, aspect="auto", origin="lower", vmin=0, vmax=1,
                          cmap="viridis", interpolation="nearest",
                          extent=(0, len(act) * dt, -0.5, len(idx) - 0.5))
        ax.set_yticks(range(len(idx)), [names[i] for i in idx], fontsize=6)
        ax.set_title(f"{traces.name}, episode {episode}" + (f": {side}" if side else ""),
                     fontsize="small")
    fig.colorbar(image, ax=axes[:-1, 0].tolist(), label="excitation")
    ax = axes[-1, 0]
    chosen = list(trace_muscles) if trace_muscles is not None else list(
        np.argsort(-np.nanvar(act, 0))[: min(4, n)])  # the most modulated muscles
    for i in chosen:
        ax.plot(t, act[:, i], lw=1, label=names[i])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("excitation")
    ax.set_xlim(0, len(act) * dt)
    ax.legend(fontsize="x-small", ncols=min(4, len(chosen)))
    return _done(fig, save)


# ---- episode lengths -------------------------------------------------------------------
def episode_length_boxplot(data: Table, dt: float | None = 0.01, n_boot: int = 10_000,
                           save: PathLike | None = None) -> Figure:
    """Paper 004 Fig. 3 style: episode-length box plots per milestone (all test episodes
    of all runs) with the bootstrap 95 % interval of the mean as a red bar. `data`:
    `episode_lengths` output or a run/sweep folder. `dt` (s per step) gives seconds;
    None plots steps."""
    from loco.loop.milestones import bootstrap_ci

    df = R.episode_lengths(data) if not isinstance(data, pd.DataFrame) else data
    _need(df, ["milestone", "length"], "the episode-length table")
    order = list(dict.fromkeys(df["milestone"]))
    scale = dt if dt is not None else 1.0
    values = [df.loc[df["milestone"] == m, "length"].to_numpy(float) * scale for m in order]
    fig, axes = figure(1, 1, size=(max(4.0, 1.1 * len(order) + 1.5), 3.4))
    ax = axes[0, 0]
    ax.boxplot(values, tick_labels=order, showmeans=True)
    for i, v in enumerate(values, start=1):
        low, high = bootstrap_ci(v, n_boot=n_boot)
        ax.plot([i + 0.3, i + 0.3], [low, high], color="tab:red", lw=3,
                label="bootstrap 95 % CI of mean" if i == 1 else None)
    ax.set_ylabel("episode length (s)" if dt is not None else "episode length (steps)")
    ax.set_xlabel("milestone")
    ax.tick_params(axis="x", labelrotation=30, labelsize="small")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3, axis="y")
    return _done(fig, save)
