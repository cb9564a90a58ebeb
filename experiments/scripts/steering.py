"""Steering to targets from standing at rest (paper 000 section 2.1, difficulty 2): targets
reached per 10 s episode, cross-track and heading error, pelvis paths with the targets.

Deterministic episodes in the run's evaluation setting (for `+experiment=walk3d_steer`: the
standing keyframe at rest, 0.02 rad joint noise, unassisted), at ``--difficulty`` (the run's
own by default), a target counted as the run counts it (`env.target_reach_m`). Several
checkpoints give one row each and a row of all of them. Writes
`experiments/results/<name>.csv` (per episode), `.md` and `_paths.png`; rollouts stay in
`<run>/rollouts/`.

    python experiments/scripts/steering.py <run dir> --checkpoint frames_000150000[,...]
        [--episodes 20] [--difficulty 2] [--name NAME]
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "results"


def main() -> None:
    import matplotlib
    import pandas as pd
    from omegaconf import OmegaConf

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from loco.analysis.rollout import load_rollout, record_rollout, rollout_path
    from loco.analysis.steering import episode_steering

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run")
    parser.add_argument("--checkpoint", required=True,
                        help="one or several, comma-separated: frames_000150000,last")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--difficulty", type=int, default=None)
    parser.add_argument("--name", default=None)
    args = parser.parse_args()
    run = Path(args.run)
    if not (run / "config.yaml").is_file():
        parser.error(f"{run}: not a run folder (no config.yaml)")
    cfg = OmegaConf.load(run / "config.yaml")
    d = int(cfg.env.get("difficulty", 0) if args.difficulty is None else args.difficulty)
    if d < 1:
        parser.error(f"--difficulty {d}: steering needs targets (difficulty 1 or 2)")
    steps = int(cfg.get("eval_env", {}).get("max_episode_steps")
                or cfg.env.max_episode_steps)
    checkpoints = [c for c in args.checkpoint.split(",") if c]
    name = args.name or f"{run.name}_steering_d{d}"
    rows, paths = [], {}
    for ck in checkpoints:
        path = rollout_path(run, f"steer_d{d}_{args.episodes}_{ck}")
        if not path.is_file():
            record_rollout(run, name=path.stem, episodes=args.episodes, checkpoint=ck,
                           max_steps=steps, env_overrides={"difficulty": d})
        r = load_rollout(path)
        for i in range(args.episodes):
            rows.append({"checkpoint": ck, "episode": i,
                         **episode_steering(r, i, max_steps=steps)})
            xy, tgt = r.episode("ground_xy", i), r.episode("target_xy", i)
            paths.setdefault(ck, []).append((xy, tgt))
    df = pd.DataFrame(rows)
    OUT.mkdir(parents=True, exist_ok=True)
    df.to_csv(OUT / f"{name}.csv", index=False, float_format="%.3f")

    fig, axes = plt.subplots(1, len(paths), figsize=(5 * len(paths), 5), squeeze=False)
    for ax, (ck, eps) in zip(axes[0], paths.items()):
        for xy, tgt in eps:
            line, = ax.plot(xy[:, 0], xy[:, 1], lw=0.8)
            seen = np.unique(tgt[~np.isnan(tgt).any(1)], axis=0)
            ax.plot(seen[:, 0], seen[:, 1], "*", color=line.get_color(), ms=7)
        ax.set(title=ck, xlabel="forward (m)", ylabel="left (m)", aspect="equal")
    fig.tight_layout()
    fig.savefig(OUT / f"{name}_paths.png", dpi=110)

    cmd = (f"python experiments/scripts/steering.py {args.run} --checkpoint {args.checkpoint} "
           f"--episodes {args.episodes} --difficulty {d} --name {name}")
    reach = cfg.env.get("target_reach_m")
    rule = (f"once the pelvis is within {reach} m of it" if reach is not None
            else "by L2M2019's stay rule")
    lines = [f"# Steering to targets at difficulty {d} from standing at rest ({name})", "",
             f"Machine: {platform.machine()}. Command: `{cmd}`.", "",
             f"Deterministic episodes of up to {steps * 0.01:g} s in the run's evaluation "
             f"setting; a target counts {rule}.", "",
             "Per checkpoint: episodes, episodes that lasted, targets reached per episode "
             "(mean +- 95 % CI over episodes, min-max), pelvis path length, RMS cross-track "
             "error (distance from the line from the previous target to the current one), "
             "mean heading error (travel direction over 0.5 s vs the direction to the "
             "target, while faster than 0.3 m/s).", "",
             "| checkpoint | episodes | lasted | targets per episode | path (m) "
             "| cross-track RMS (m) | heading error (deg) |",
             "|---|---|---|---|---|---|---|"]
    groups = list(df.groupby("checkpoint", sort=False))
    if len(groups) > 1:
        groups.append(("all", df))
    for ck, g in groups:
        ci = 1.96 * g.targets.std(ddof=1) / np.sqrt(len(g)) if len(g) > 1 else np.nan
        lines.append(f"| {ck} | {len(g)} | {int(g.lasted.sum())} | {g.targets.mean():.2f} +- "
                     f"{ci:.2f} ({g.targets.min()}-{g.targets.max()}) | {g.path_m.mean():.1f} "
                     f"| {g.cross_track_rms_m.mean():.2f} | {g.heading_err_deg.mean():.1f} |")
    lines += ["", f"Pelvis paths and the targets each episode saw: `{name}_paths.png`; per "
              f"episode: `{name}.csv`."]
    (OUT / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
