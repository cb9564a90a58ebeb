"""Paper 000's IMU claim on the 3D walker (section 2.1, Eq. 10, Fig. 8): runs of
`+experiment=walk3d_imu` (the IMU terms added) against `+experiment=walk3d_finetune` (the
same budget without them), each seed's policy at the checkpoints given, measured from the
standing keyframe at rest (its `eval_env`: 0.02 rad joint noise, no assist, up to 10 s).

Per episode: the pelvis IMU roll/pitch/yaw RMSE against the participant over the first 5 s
(`loco.analysis.gait.imu_table`), the mean pelvis pitch over those 5 s (the trunk is rigid on
the pelvis in this body, so it is the trunk pitch) minus the participant's mean, and whether
the pelvis passed 5 m; the RMSEs again over only the episodes that stayed up the 5 s (`*_up`:
the fall's own swing left out, at the price of choosing episodes). Per arm: the mean over
seeds (each seed the mean of its episodes over every checkpoint given: several late
checkpoints average out how much a fine-tune's evaluations swing from one checkpoint to the
next) with a Student-t 95 % interval over seeds. The registered agent the arms start from
is measured the same way as the row `start`. Writes `experiments/results/<name>.{csv,md}`,
`<name>_imu.png` (Fig. 8: each arm's first episode vs the participant), `<name>_rmse.png`
and `<name>_curves.png` (each run's periodic evaluations).

    python experiments/scripts/imu_ablation.py <run dir> [<run dir> ...]
        [--episodes 10] [--checkpoint last[,frames_000140000,...]] [--name imu_ablation]
"""

from __future__ import annotations

import argparse
import platform
import tempfile
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "results"
AXES = ("roll", "pitch", "yaw")
SECONDS = 5.0
# Student-t 0.975 quantiles by degrees of freedom (a two-sided 95 % interval of a mean)
T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
        9: 2.262, 10: 2.228}


def arm(cfg) -> str:
    """`imu` when the run's reward has a nonzero imu_* term, else `control`."""
    terms = cfg.env.reward.terms
    return "imu" if any(k.startswith("imu_") and float(v) != 0 for k, v in terms.items()) \
        else "control"


def mean_ci(values: np.ndarray) -> tuple[float, float]:
    """Mean and the half-width of its Student-t 95 % interval over the values that are not
    nan (a seed with no episode to measure); nan half-width for one value."""
    values = np.asarray(values, dtype=float)
    values = values[~np.isnan(values)]
    n = len(values)
    if n == 0:
        return float("nan"), float("nan")
    if n < 2:
        return float(values.mean()), float("nan")
    half = T975.get(n - 1, 1.96) * values.std(ddof=1) / np.sqrt(n)
    return float(values.mean()), float(half)


def episode_rows(rollout, reference) -> list[dict]:
    """The ablation's figures of each recorded episode (module docs)."""
    from loco.analysis import gait

    rows = []
    for i in range(len(rollout.lengths)):
        imu = gait.imu_table({"r": rollout}, reference, SECONDS, episode=i).iloc[0]
        n = int(imu.steps)
        pitch = np.degrees(rollout.episode("imu_rpy", i)[:n, 1])
        ref_pitch = np.degrees(reference.at_step(np.arange(n))[:, 1])
        xy = rollout.episode("ground_xy", i)
        up = n * rollout.dt >= SECONDS - 1e-9
        rows.append({"episode": i, "seconds": len(xy) * rollout.dt,
                     **{f"rmse_{a}_deg": float(imu[f"rmse_{a}_deg"]) for a in AXES},
                     **{f"rmse_{a}_up_deg": float(imu[f"rmse_{a}_deg"]) if up else np.nan
                        for a in AXES},
                     "up_5s": up,
                     "pitch_mean_deg": float(pitch.mean()),
                     "pitch_offset_deg": float(pitch.mean() - ref_pitch.mean()),
                     "pitch_offset_up_deg": float(pitch.mean() - ref_pitch.mean()) if up
                     else np.nan,
                     "past_5m": bool((xy[:, 0] - xy[0, 0]).max() >= 5.0)})
    return rows


def measure(run: Path, episodes: int, checkpoint: str, out_dir: Path | None = None):
    """Record (or reuse) `episodes` deterministic episodes of `run` in its eval setting."""
    from loco.analysis.rollout import load_rollout, record_rollout, rollout_path

    name = f"imu_ablation_{episodes}_{checkpoint}"
    path = rollout_path(out_dir or run, name)
    if not path.is_file():
        record_rollout(run, name=name, episodes=episodes, checkpoint=checkpoint,
                       max_steps=1000, out_dir=out_dir)
    return load_rollout(path)


FIGURES = ([f"rmse_{a}_deg" for a in AXES] + [f"rmse_{a}_up_deg" for a in AXES]
           + ["pitch_offset_deg", "pitch_offset_up_deg", "past_5m", "up_5s"])


def paired(df, arm: str = "imu", against: str = "control") -> dict | None:
    """`arm` minus `against` seed by seed (the same seed: the same starts and the same
    training randomness), mean and Student-t 95 % half-width over seeds; None unless both
    arms have two or more seeds in common."""
    per_seed = df.groupby(["arm", "seed"])[FIGURES].mean()
    if arm not in per_seed.index.get_level_values(0) or \
            against not in per_seed.index.get_level_values(0):
        return None
    diff = (per_seed.loc[arm] - per_seed.loc[against]).dropna(how="all")
    if len(diff) < 2:
        return None
    row = {"arm": f"{arm} - {against}", "seeds": len(diff)}
    for col in FIGURES:
        row[col], row[f"{col}_ci"] = mean_ci(diff[col].to_numpy())
    return row


def summary(df) -> list[dict]:
    """Per arm: seeds, mean and 95 % half-width over seeds of each figure."""
    rows = []
    per_seed = df.groupby(["arm", "run"], sort=False).mean(numeric_only=True).reset_index()
    for name, g in per_seed.groupby("arm", sort=False):
        row = {"arm": name, "seeds": len(g)}
        for col in FIGURES:
            row[col], row[f"{col}_ci"] = mean_ci(g[col].to_numpy())
        rows.append(row)
    return rows


def main() -> None:
    import matplotlib
    import pandas as pd
    from omegaconf import OmegaConf

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from loco.agents import agent_dir
    from loco.analysis import gait
    from loco.data import load_imu_reference

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--checkpoint", default="last",
                        help="checkpoint name(s) in each run's checkpoints/, comma-separated")
    parser.add_argument("--agent", default="walk3d_from_rest",
                        help="the registered agent the arms start from (row `start`)")
    parser.add_argument("--name", default="imu_ablation")
    args = parser.parse_args()
    for run in args.runs:
        if not (run / "config.yaml").is_file():
            parser.error(f"{run}: not a run folder (no config.yaml)")
    reference = load_imu_reference(None)
    rows, firsts = [], {}
    sources = [("start", agent_dir(args.agent), "agent",
                Path(tempfile.gettempdir()) / f"loco_{args.agent}")]
    checkpoints = [c.strip() for c in args.checkpoint.split(",") if c.strip()]
    for r in args.runs:
        missing = [c for c in checkpoints if not (r / "checkpoints" / f"{c}.pt").is_file()]
        if missing:
            parser.error(f"{r}: no checkpoints/{missing[0]}.pt; give names from its "
                         "checkpoints/ folder (without .pt)")
    sources += [(arm(OmegaConf.load(r / "config.yaml")), r, c, None)
                for r in args.runs for c in checkpoints]
    for label, run, checkpoint, out_dir in sources:
        r = measure(run, args.episodes, checkpoint, out_dir)
        firsts.setdefault(label, r)
        seed = OmegaConf.load(run / "config.yaml").seed
        rows += [{"arm": label, "run": str(run), "seed": int(seed), "checkpoint": checkpoint, **e}
                 for e in episode_rows(r, reference)]
    df = pd.DataFrame(rows)
    df.to_csv(OUT / f"{args.name}.csv", index=False, float_format="%.3f")
    table = summary(df)
    pair = paired(df)
    pd.DataFrame(table + ([pair] if pair else [])).to_csv(
        OUT / f"{args.name}_summary.csv", index=False, float_format="%.3f")
    gait.imu_tracking(firsts, reference, SECONDS, save=OUT / f"{args.name}_imu.png")

    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    width = 0.8 / len(table)
    for j, row in enumerate(table):
        x = np.arange(3) + j * width
        ax.bar(x, [row[f"rmse_{a}_deg"] for a in AXES], width,
               yerr=[row[f"rmse_{a}_deg_ci"] for a in AXES], capsize=3,
               label=f"{row['arm']} ({row['seeds']} seed{'s' * (row['seeds'] > 1)})")
    ax.set_xticks(np.arange(3) + 0.4 - width / 2, AXES)
    ax.set_ylabel(f"pelvis IMU RMSE over {SECONDS:g} s (deg)")
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(OUT / f"{args.name}_rmse.png", dpi=110)

    fig, ax = plt.subplots(figsize=(6.4, 3.2))  # the runs' periodic evaluations
    for run in args.runs:
        if (run / "eval.csv").is_file():
            ev = pd.read_csv(run / "eval.csv")
            label = f"{arm(OmegaConf.load(run / 'config.yaml'))} seed "
            label += str(OmegaConf.load(run / "config.yaml").seed)
            ax.plot(ev.frames / 1e3, ev.eval_seconds, marker=".",
                    ls="-" if label.startswith("imu") else "--", label=label)
    ax.set_xlabel("frames (k)")
    ax.set_ylabel("evaluation: mean seconds up")
    ax.legend(fontsize="x-small", ncol=2)
    fig.tight_layout()
    fig.savefig(OUT / f"{args.name}_curves.png", dpi=110)

    def cell(row: dict, col: str, fmt: str = "{:.2f}") -> str:
        ci = row[f"{col}_ci"]
        if np.isnan(row[col]):
            return "-"
        return fmt.format(row[col]) + ("" if np.isnan(ci) else " +- " + fmt.format(ci))

    cmd = ("python experiments/scripts/imu_ablation.py " + " ".join(map(str, args.runs))
           + f" --episodes {args.episodes} --checkpoint {args.checkpoint} --name {args.name}")
    lines = [f"# Paper 000's IMU terms on the 3D walker ({args.name})", "",
             f"Machine: {platform.machine()}. Command: `{cmd}`.", "",
             "Task: the 3D 22-muscle walker (elastic-tendon fit, torsional foot friction, a gait "
             "clock, imitation of the measured gait, no target field: not paper 000's "
             "observation or reward) fine-tuned from the registered agent "
             f"`{args.agent}` with (`imu`, `+experiment=walk3d_imu`) and without (`control`, "
             "`+experiment=walk3d_finetune`) the Eq. 10 IMU terms; `start` is the agent "
             f"itself. Each policy (checkpoints {', '.join(checkpoints)}): "
             f"{args.episodes} deterministic episodes from the standing keyframe at rest with "
             "0.02 rad joint noise, unassisted, up to 10 s. Figures: mean over seeds of each "
             "seed's episode mean, +- the Student-t 95 % half-width over seeds; pitch offset "
             "= the mean pelvis (trunk) pitch minus the participant's over the first 5 s; "
             "`imu - control`: the difference seed by seed (same seed, same starts), its "
             "mean and 95 % half-width over seeds.", "",
             "| arm | seeds | roll RMSE (deg) | pitch RMSE (deg) | yaw RMSE (deg) "
             "| trunk pitch offset (deg) | past 5 m (fraction) | up 5 s (fraction) |",
             "|---|---|---|---|---|---|---|---|"]
    rows = table + ([pair] if pair else [])
    for row in rows:
        lines.append(f"| {row['arm']} | {row['seeds']} | {cell(row, 'rmse_roll_deg')} "
                     f"| {cell(row, 'rmse_pitch_deg')} | {cell(row, 'rmse_yaw_deg')} "
                     f"| {cell(row, 'pitch_offset_deg')} | {cell(row, 'past_5m')} "
                     f"| {cell(row, 'up_5s')} |")
    lines += ["", "Over only the episodes that stayed up the 5 s (a seed with none is left "
              "out of its arm's mean):", "",
              "| arm | roll RMSE (deg) | pitch RMSE (deg) | yaw RMSE (deg) "
              "| trunk pitch offset (deg) |", "|---|---|---|---|---|"]
    for row in rows:
        lines.append(f"| {row['arm']} | {cell(row, 'rmse_roll_up_deg')} "
                     f"| {cell(row, 'rmse_pitch_up_deg')} | {cell(row, 'rmse_yaw_up_deg')} "
                     f"| {cell(row, 'pitch_offset_up_deg')} |")
    lines += ["", f"Per episode: `{args.name}.csv`; the table: `{args.name}_summary.csv`; "
              f"Fig. 8 (first episode of each arm): `{args.name}_imu.png`; RMSE "
              f"bars: `{args.name}_rmse.png`; the runs' periodic evaluations (5 episodes "
              f"each): `{args.name}_curves.png`."]
    (OUT / f"{args.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
