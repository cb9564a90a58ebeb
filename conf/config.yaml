# loco top-level config. Choose an algorithm with `+algo=<name>` (see conf/algo/).
defaults:
  - env: gym
  - buffer: plain
  - collector: sync
  - logger: csv
  - _self_

seed: 0
device: auto              # cpu | cuda | cuda:N | auto (cuda when available)
num_threads: 1            # torch intra-op threads (null: torch's default); 1 avoids
                          # oversubscribing cores shared with env stepping and collectors
total_frames: 20000       # environment frames to collect in total
frames_per_batch: 200     # frames per collector batch (one metrics row each)
eval_every: 5000          # frames between deterministic evaluations (0: never)
eval_episodes: 5
eval_env: {}              # env overrides for evaluations, e.g. +eval_env.reference_init=0.0
checkpoint_every: 5000    # frames between checkpoints (0: only at the end)
resume: null              # path of a run folder to continue
stages: []                # a staged run: [{name, frames, set: {env: ..., algo: ...}, start,
                          #   replay, curricula, milestone_episodes}] (loco/loop/stages.py)
checkpoint:
  buffer: stop            # replay buffer too: stop (at the end and at Ctrl-C/SIGTERM), true (every
                          #   checkpoint; large), false (never); an off-policy resume needs it
  snapshots: false        # true: also keep the policy at every checkpoint as
                          #   checkpoints/frames_<N>.pt (no optimiser/buffer; for learning curves)
progress: true            # tqdm progress bar

hydra:
  run:
    dir: ${loco_run_dir:${resume},runs/${oc.select:algo.name,none}/${now:%Y-%m-%d_%H-%M-%S}}
  sweep:
    dir: multirun/${oc.select:algo.name,none}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
