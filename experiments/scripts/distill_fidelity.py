"""How closely a distilled student (`+experiment=walk3d_student`) acts as its teacher does,
on the states the teacher visits (paper 000 section 2.3, Eq. 17).

The teacher walks from the standing keyframe at rest in the student's evaluation setting
(deterministic, `episodes` episodes of up to 10 s); at every state both policies' mean
excitations are computed: the teacher on its own observation, the student on the same
state with (a) the real target field it observes in its env, (b) the field replaced by
N(0, noise_std) noise, as during distillation, (c) the field zeroed. Reported per case: the
RMSE of the excitations against the teacher's and the largest per-muscle RMSE. A student
that matches the teacher under (b) but not (a) learned to copy it but not to ignore a real
field; one that matches under neither was not distilled far enough.

    python experiments/scripts/distill_fidelity.py <student run dir> [--checkpoint last]
        [--episodes 3] [--name NAME]
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

import numpy as np
import torch

OUT = Path(__file__).resolve().parents[1] / "results"


def mean_action(loaded, obs: torch.Tensor) -> torch.Tensor:
    """The policy's deterministic excitation for a batch of observations."""
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    td = TensorDict({"observation": obs}, batch_size=obs.shape[:1])
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        return loaded.policy(td)["action"]


def main() -> None:
    import pandas as pd
    from omegaconf import OmegaConf
    from torchrl.envs.utils import step_mdp

    from loco.algos.sac_vec_distill import field_slot, teacher_checkpoint
    from loco.evaluate import load_policy
    from loco.loop.env_info import env_info
    from loco.objectives.distill import with_field, without_field

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--checkpoint", default="last")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--name", default=None)
    args = parser.parse_args()
    cfg = OmegaConf.load(args.run / "config.yaml")
    if "teacher" not in cfg.algo:
        parser.error(f"{args.run}: not a distillation run (no algo.teacher)")
    teacher_dir, teacher_file = teacher_checkpoint(cfg.algo.teacher)
    student = load_policy(args.run, args.checkpoint)
    teacher = load_policy(teacher_dir, teacher_file.stem)
    env = student.make_env(single_world=True)
    tenv = teacher.make_env(single_world=True)
    at, width = field_slot(env_info(tenv)["obs_groups"], env_info(env)["obs_groups"])
    tenv.close()
    gen = torch.Generator().manual_seed(0)
    states = []
    for ep in range(args.episodes):
        env.set_seed(7_000_003 + ep)
        td = env.reset()
        for _ in range(1000):
            obs = td["observation"].reshape(1, -1)
            body = without_field(obs, at, width)
            states.append((obs, body))
            td.set("action", mean_action(teacher, body).reshape(env.action_spec.shape))
            td = env.step(td)
            if bool(td["next", "done"].any()):
                break
            td = step_mdp(td)
    env.close()
    obs = torch.cat([s[0] for s in states])
    body = torch.cat([s[1] for s in states])
    target = mean_action(teacher, body)
    noise = torch.randn(len(body), width, generator=gen) * float(cfg.algo.noise_std)
    cases = {"real field": obs, "noise field (as distilled)": with_field(body, noise, at),
             "zero field": with_field(body, torch.zeros(len(body), width), at)}
    table = []
    for case, x in cases.items():
        err = (mean_action(student, x) - target).numpy()
        per_muscle = np.sqrt((err ** 2).mean(0))
        table.append({"case": case, "states": len(body),
                      "rmse": float(np.sqrt((err ** 2).mean())),
                      "worst_muscle_rmse": float(per_muscle.max())})
    df = pd.DataFrame(table)
    name = args.name or f"{args.run.name}_{args.checkpoint}_distill_fidelity"
    df.to_csv(OUT / f"{name}.csv", index=False, float_format="%.4f")
    cmd = (f"python experiments/scripts/distill_fidelity.py {args.run} --checkpoint "
           f"{args.checkpoint} --episodes {args.episodes} --name {name}")
    lines = [f"# Distilled student against its teacher ({name})", "",
             f"Machine: {platform.machine()}. Command: `{cmd}`.", "",
             f"The teacher (`{cfg.algo.teacher}`) walks {args.episodes} deterministic "
             "episode(s) from the standing keyframe at rest in the student's evaluation "
             f"setting ({len(body)} states); excitations in [0, 1], RMSE against the "
             "teacher's at the same states.", "",
             "| student's field input | states | excitation RMSE | worst muscle's RMSE |",
             "|---|---|---|---|"]
    lines += [f"| {r.case} | {r.states} | {r.rmse:.4f} | {r.worst_muscle_rmse:.4f} |"
              for r in df.itertuples()]
    (OUT / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
