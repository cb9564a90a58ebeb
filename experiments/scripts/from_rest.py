"""Issue 5's bar on a Walk checkpoint: does it walk 5 m to the target from standing at rest?

Deterministic, unassisted episodes of up to 10 s from the standing pose at rest, three ways:
``keyframe`` the body's standing keyframe as a plain reset (`env.reference_init=0`, the
imitation clock at phase 0; one episode, as the policy and physics are deterministic),
``keyframe_noise`` the same with `env.init_noise` on every joint angle (``--noise`` rad,
``--episodes`` draws), and ``standing_clock`` the start blend 0 at speed 0 (the standing
joint angles, the pelvis as measured there, the clock at a phase drawn from the run's
`env.reference_init_phase`: what `start_grid.py`'s (0, 0) cell runs). Per episode: when the
pelvis passed the target (difficulty 1's, `sink_r` ahead: 5 m by default), its lateral
offset there, how near it came to the target, the steps taken; and the pelvis IMU of the
keyframe episode against the participant's over its first 5 s (paper 000 Fig. 8, RMSE).
Writes `experiments/results/<name>.csv`, `.md`, `_paths.png` and `_imu.png`;
rollouts stay in `<run>/rollouts/`.

    python experiments/scripts/from_rest.py <run dir> --checkpoint frames_000890000
        [--episodes 20] [--noise 0.02] [--set KEY=VALUE ...] [--name NAME]
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

import numpy as np
from env_sets import key_values, sets_tag
from start_grid import cell_overrides, run_assist

OUT = Path(__file__).resolve().parents[1] / "results"


def episode_row(xy: np.ndarray, dt: float, steps: int, target: np.ndarray) -> dict:
    """The bar's figures of one pelvis path ``xy`` [T, 2] (from its start); ``target`` the
    target's (forward, left) position, straight ahead."""
    past = np.flatnonzero(xy[:, 0] >= target[0])
    at = int(past[0]) if len(past) else None
    return {"seconds": len(xy) * dt, "forward_m": float(xy[-1, 0]),
            "past_target": at is not None, "t_target_s": np.nan if at is None else at * dt,
            "lateral_at_target": np.nan if at is None else float(xy[at, 1]),
            "nearest_target_m": float(np.hypot(*(xy - target).T).min()), "foot_steps": steps}


def main() -> None:
    import matplotlib
    import pandas as pd
    from omegaconf import OmegaConf

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from loco.analysis import gait
    from loco.analysis.rollout import load_rollout, record_rollout, rollout_path

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run")
    parser.add_argument("--checkpoint", required=True, help="e.g. frames_000890000 or best")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--noise", type=float, default=0.02,
                        help="rad of uniform joint-angle noise for keyframe_noise")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="env key changed in every episode (YAML value), e.g. mjcf=x.xml")
    parser.add_argument("--name", default=None)
    args = parser.parse_args()
    changed = key_values(parser, "--set", args.set, "mjcf=x.xml")
    run, assist = run_assist(parser, args.run)
    env = OmegaConf.load(run / "config.yaml").env
    sink = [float(r) for r in env.get("sink_r", [5.0, 5.0])]
    if env.get("difficulty") != 1 or sink[0] != sink[1]:
        parser.error(f"{run}: env.difficulty={env.get('difficulty')}, env.sink_r={sink}; the "
                     "bar is a fixed target straight ahead (difficulty 1, sink_r [r, r])")
    target = np.array([sink[0], 0.0])
    name = args.name or f"{run.parent.name}_{args.checkpoint}_from_rest"
    base = cell_overrides(0.0, 0.0, assist, changed)
    keyframe = {**{k: v for k, v in base.items() if not k.startswith("reference_init")},
                "reference_init": 0.0}
    starts = {"keyframe": (keyframe, 1),
              "keyframe_noise": ({**keyframe, "init_noise": args.noise}, args.episodes),
              "standing_clock": (base, args.episodes)}
    tag = sets_tag(changed)
    rows, paths, loaded = [], {}, {}
    for start, (overrides, n) in starts.items():
        noise = f"_n{args.noise:g}" if start == "keyframe_noise" else ""
        path = rollout_path(run, f"rest_{start}{noise}{n}{tag}_{args.checkpoint}")
        if not path.is_file():
            record_rollout(run, name=path.stem, episodes=n, checkpoint=args.checkpoint,
                           max_steps=1000, env_overrides=overrides)
        r = loaded[start] = load_rollout(path)
        for i in range(n):
            xy = r.episode("ground_xy", i)
            xy = xy - xy[0]
            paths.setdefault(start, []).append(xy)
            rows.append({"start": start, "episode": i,
                         **episode_row(xy, r.dt, len(gait.foot_steps(r, i)), target)})
    df = pd.DataFrame(rows)
    df.to_csv(OUT / f"{name}.csv", index=False, float_format="%.3f")

    fig, axes = plt.subplots(len(paths), 1, figsize=(9, 2.0 * len(paths)), sharex=True,
                             sharey=True)
    for ax, (start, xys) in zip(np.atleast_1d(axes), paths.items()):
        for xy in xys:
            ax.plot(xy[:, 0], xy[:, 1], lw=0.8)
        ax.plot(*target, "r*", ms=12)
        ax.set(title=start, ylabel="left (m)", ylim=(-1.5, 1.5), aspect="equal")
    np.atleast_1d(axes)[-1].set_xlabel("forward (m)")
    fig.tight_layout()
    fig.savefig(OUT / f"{name}_paths.png", dpi=110)

    d = target[0]
    cmd = (f"python experiments/scripts/from_rest.py {args.run} --checkpoint {args.checkpoint} "
           f"--episodes {args.episodes} --noise {args.noise:g}"
           + "".join(f" --set {kv}" for kv in args.set) + f" --name {name}")
    lines = [f"# Walking {d:g} m to the target from standing at rest ({name})", "",
             f"Machine: {platform.machine()}. Command: `{cmd}`.", "",
             "Deterministic, unassisted episodes of up to 10 s (`"
             "experiments/scripts/from_rest.py`). "
             f"Per start: episodes, past the target ({d:g} m forward), mean seconds, mean "
             "time to it, mean and largest |lateral offset| there, mean nearest approach "
             "to the target and the episodes that came within 1 m of it (stopped there or "
             "passed by), mean foot steps.", "",
             f"| start | episodes | past {d:g} m | mean s | t to {d:g} m (s) "
             "| abs lateral there (m) | nearest to target (m) | within 1 m | foot steps |",
             "|---|---|---|---|---|---|---|---|---|"]
    for start, g in df.groupby("start", sort=False):
        lat = g.lateral_at_target.abs()
        lines.append(f"| {start} | {len(g)} | {int(g.past_target.sum())} | {g.seconds.mean():.2f} "
                     f"| {g.t_target_s.mean():.2f} | {lat.mean():.2f} (max {lat.max():.2f}) "
                     f"| {g.nearest_target_m.mean():.2f} | {int((g.nearest_target_m <= 1).sum())} "
                     f"| {g.foot_steps.mean():.1f} |")
    lines += ["", f"Pelvis paths: `{name}_paths.png`; per episode: `{name}.csv`."]
    try:  # paper 000 Fig. 8 on the keyframe episode
        imu = gait.imu_table({"keyframe": loaded["keyframe"]}).iloc[0]
        gait.imu_tracking({"keyframe": loaded["keyframe"]}, save=OUT / f"{name}_imu.png")
        lines += ["", "Pelvis IMU of the keyframe episode vs the participant over the first "
                  f"{imu.steps * loaded['keyframe'].dt:.0f} s, RMSE: roll "
                  f"{imu.rmse_roll_deg:.1f} deg, pitch {imu.rmse_pitch_deg:.1f} deg, yaw "
                  f"{imu.rmse_yaw_deg:.1f} deg (`{name}_imu.png`)."]
    except ValueError as e:  # a body without the IMU sensor
        lines += ["", f"No IMU comparison: {e}"]
    (OUT / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
