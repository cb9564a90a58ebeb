"""Paper 003 figures from an `+algo=aip env=exosuit` run folder.

- Fig. 3 (`exosuit_adaptation`): stage cost, peak knee error and EMG effort per gait
  sample of the online sessions (metrics.csv: one row per gait sample with `participant`,
  `session` and the sample's measures), mean over a participant's sessions with a 95 %
  interval, and the no-assistance baseline EMG effort (participants.csv) dashed.
- Fig. 4 (`exosuit_timing`): the adaptation of the control timings: mean differences
  between the robot's commands and the human's measured gait events,
  dt_A = t1 - t_A, dd_A = d1 - d_A, dt_C = t2 - t_C, dd_C = d2 - d_C (% of the cycle),
  for the offline policy and the adapted policy. The traces come from
  `record_exosuit_timing(run)` (`rollouts/exosuit_timing.npz`): the checkpoint's actors
  rolled out without noise on each participant: the offline actor, and each participant's
  own adapted actor (after its last session; the checkpoint's `extra["adapted_actors"]`).
  Runs made before the recipe kept those have only the last session's actor, which is then
  used for every participant (`adapted_on` says which participant it adapted on).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from loco.analysis import runs as R
from loco.analysis.plots import _done, figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

PathLike = str | Path
MEASURES = ("stage_cost", "peak_knee_error", "emg_effort")
DELTAS = ("dt_A", "dd_A", "dt_C", "dd_C")
TIMING_FILE = "exosuit_timing"
AIP = "an `+algo=aip env=exosuit` run (the online sessions log one metrics row per gait sample)"


def gait_samples(data: pd.DataFrame | PathLike) -> pd.DataFrame:
    """metrics.csv rows of the online sessions with `sample` (0.. within each run,
    participant and session) added."""
    df = R.load_metrics(data, config=["seed"]) if not isinstance(data, pd.DataFrame) else data
    missing = [c for c in ("participant", "session", *MEASURES) if c not in df.columns]
    if missing:
        raise R.RunFolderError(f"the metrics table has no column(s) {missing}: it is not "
                               f"from {AIP}.")
    df = df.sort_values(["run", "frames"]).copy()
    df["sample"] = df.groupby(["run", "participant", "session"]).cumcount()
    return df.reset_index(drop=True)


def _ci95(values: np.ndarray) -> float:
    """Half width of the normal 95 % interval of the mean (0 for one value)."""
    return 1.96 * float(np.std(values, ddof=1)) / np.sqrt(len(values)) if len(values) > 1 \
        else 0.0


def adaptation_table(data: pd.DataFrame | PathLike) -> pd.DataFrame:
    """Per participant, measure and gait sample: mean over sessions (all runs), the 95 %
    interval half width and the number of sessions."""
    df = gait_samples(data)
    rows = []
    for (pid, sample), g in df.groupby(["participant", "sample"]):
        for m in MEASURES:
            v = g[m].dropna().to_numpy(float)
            rows.append({"participant": int(pid), "sample": int(sample), "measure": m,
                         "mean": float(v.mean()) if len(v) else np.nan, "ci95": _ci95(v),
                         "sessions": len(v)})
    return pd.DataFrame(rows)


def participants_table(run: PathLike) -> pd.DataFrame:
    """participants.csv (paper 003 Table 1 analogue): per participant the no-assistance
    baseline, the offline policy and the mean over the adapted sessions."""
    return R._load_csv(run, "participants.csv", config=False)


def _baselines(run: PathLike) -> dict[int, float]:
    try:
        parts = R._load_csv(run, "participants.csv", config=False)
    except R.RunFolderError:
        return {}
    if "baseline_emg_effort" not in parts:
        return {}
    return {int(p): float(v) for p, v in parts.groupby("participant")["baseline_emg_effort"]
            .mean().items()}


def exosuit_adaptation(data: PathLike | pd.DataFrame, baselines: dict[int, float] | None = None,
                       save: PathLike | None = None) -> Figure:
    """Paper 003 Fig. 3: one column per participant, rows stage cost, peak knee error and
    EMG effort vs gait sample of the online sessions (mean over sessions, 95 % band); the
    dashed line is the participant's no-assistance EMG effort (participants.csv)."""
    table = adaptation_table(data)
    if baselines is None:
        baselines = _baselines(data) if not isinstance(data, pd.DataFrame) else {}
    pids = sorted(table["participant"].unique())
    fig, axes = figure(len(MEASURES), len(pids), size=(2.8 * len(pids) + 0.6, 6.4),
                       sharex=True, sharey="row")
    for col, pid in enumerate(pids):
        for row, m in enumerate(MEASURES):
            ax = axes[row, col]
            t = table[(table.participant == pid) & (table.measure == m)]
            ax.plot(t["sample"], t["mean"], color="tab:blue", lw=1.3,
                    label=f"online (n={int(t['sessions'].max())} sessions)")
            ax.fill_between(t["sample"], t["mean"] - t["ci95"], t["mean"] + t["ci95"],
                            color="tab:blue", alpha=0.25, lw=0)
            if m == "emg_effort" and pid in baselines:
                ax.axhline(baselines[pid], color="k", ls="--", lw=1, label="no assistance")
            ax.grid(alpha=0.3)
            if col == 0:
                ax.set_ylabel(m.replace("_", " "))
        axes[0, col].set_title(f"participant {pid}", fontsize="small")
        axes[-1, col].set_xlabel("gait sample")
    axes[-1, 0].legend(fontsize="x-small")
    return _done(fig, save)


# ---- timing adaptation (Fig. 4) ---------------------------------------------------------
def record_exosuit_timing(run: PathLike, samples: int | None = None,
                          participants: list[int] | None = None, seed: int = 5_000_011,
                          checkpoint: str = "last") -> Path:
    """Roll out the checkpoint's offline and adapted actors (no exploration noise) for
    `samples` gait samples (default `algo.eval_samples`) on each participant (default
    `algo.participants`); save commands and measured states (% of the cycle) to
    `<run>/rollouts/exosuit_timing.npz`."""
    import torch
    from torchrl.envs.utils import step_mdp

    from loco.algos.aip import env_cfg_for
    from loco.envs import make_env
    from loco.evaluate import load_policy

    folder = Path(run)
    if not R.is_run(folder):
        raise R.RunFolderError(f"{folder} is not a run folder (no config.yaml).")
    loaded = load_policy(folder, checkpoint)
    cfg = loaded.cfg
    if "offline_actor" not in loaded.modules:
        raise R.RunFolderError(f"{folder} is not from {AIP}: its checkpoint has no "
                               "offline_actor.")
    pids = [int(p) for p in (participants or cfg.algo.participants)]
    n = int(samples or cfg.algo.eval_samples)
    command = np.zeros((2, len(pids), n, 4))
    state = np.zeros((2, len(pids), n, 5))
    adapted = (loaded.payload.get("extra") or {}).get("adapted_actors") or {}
    adapted_on = [pid if str(pid) in adapted else pids[-1] for pid in pids]
    for i in range(2):
        for j, pid in enumerate(pids):
            actor = loaded.modules["offline_actor"] if i == 0 else loaded.modules["actor"]
            if i == 1 and str(pid) in adapted:
                actor.load_state_dict(adapted[str(pid)])
            env = make_env(env_cfg_for(cfg, pid), seed=seed + 10 * pid + i)
            td = env.reset()
            for k in range(n):
                with torch.no_grad():
                    td = env.step(actor(td))
                command[i, j, k] = td["next", "command_percent"].double().numpy()
                state[i, j, k] = td["next", "state_percent"].double().numpy()
                td = step_mdp(td)
            env.close()
    out = folder / "rollouts" / f"{TIMING_FILE}.npz"
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, command=command, state=state, participants=np.array(pids),
                        policies=np.array(["offline", "adapted"]),
                        adapted_on=np.array(adapted_on))
    return out


def ensure_timing(run: PathLike, record: bool = True, **kw) -> Path:
    """`<run>/rollouts/exosuit_timing.npz`, recorded with `record_exosuit_timing(run, **kw)`
    when it is not there and `record` (else an error naming how to make it)."""
    file = Path(run) / "rollouts" / f"{TIMING_FILE}.npz"
    if file.is_file():
        return file
    if not record:
        timing_table(file)  # raises the error naming how to record it
    return record_exosuit_timing(run, **kw)


def timing_table(data: PathLike) -> pd.DataFrame:
    """Per policy, participant and delta (dt_A, dd_A, dt_C, dd_C): mean and sd over the
    recorded gait samples (% of the cycle), from `rollouts/exosuit_timing.npz`."""
    file = Path(data)
    file = file if file.suffix == ".npz" else file / "rollouts" / f"{TIMING_FILE}.npz"
    if not file.is_file():
        raise R.RunFolderError(
            f"{file} does not exist; record it with loco.analysis.exosuit."
            f"record_exosuit_timing(run_dir) on {AIP}.")
    with np.load(file) as d:
        command, state = d["command"], d["state"]
        pids, policies = d["participants"].tolist(), d["policies"].tolist()
        on = np.atleast_1d(d["adapted_on"]).astype(int)
        adapted_on = np.broadcast_to(on, (len(pids),))  # older files: one value for all
    # u = [t1, d1, t2, d2] against s = [t_A, d_A, t_C, d_C, theta]
    delta = command - state[..., :4]
    rows = []
    for i, pol in enumerate(policies):
        for j, pid in enumerate(pids):
            for k, name in enumerate(DELTAS):
                v = delta[i, j, :, k]
                rows.append({"policy": pol, "participant": int(pid), "delta": name,
                             "mean": float(v.mean()), "sd": float(v.std()),
                             "samples": len(v), "adapted_on": int(adapted_on[j])})
    return pd.DataFrame(rows)


def exosuit_timing(data: PathLike | pd.DataFrame, save: PathLike | None = None) -> Figure:
    """Paper 003 Fig. 4 (bar charts): per participant, the mean (+- sd over gait samples)
    command-minus-human timing and duration differences dt_A, dd_A, dt_C, dd_C (% of the
    cycle), offline policy vs adapted policy (module docs: which actor is "adapted")."""
    table = timing_table(data) if not isinstance(data, pd.DataFrame) else data
    pids = sorted(table["participant"].unique())
    policies = list(dict.fromkeys(table["policy"]))
    fig, axes = figure(1, len(pids), size=(2.8 * len(pids) + 0.6, 3.2), sharey=True)
    x = np.arange(len(DELTAS))
    width = 0.8 / len(policies)
    for col, pid in enumerate(pids):
        ax = axes[0, col]
        for i, pol in enumerate(policies):
            t = table[(table.participant == pid) & (table.policy == pol)].set_index("delta")
            t = t.loc[list(DELTAS)]
            ax.bar(x + (i - (len(policies) - 1) / 2) * width, t["mean"], width,
                   yerr=t["sd"], capsize=2, label=pol)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(x, [f"$\\delta {d[1]}_{d[-1]}$" for d in DELTAS])
        on = table.loc[table.participant == pid, "adapted_on"].iloc[0]
        other = f" (adapted on P{on})" if on != pid else ""
        ax.set_title(f"participant {pid}{other}", fontsize="small")
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].set_ylabel("command - human (% cycle)")
    axes[0, -1].legend(fontsize="x-small")
    return _done(fig, save)
