"""Analysis of run folders: tidy DataFrames (`loco.analysis.runs`) and the papers' figures,
one module per job (matplotlib imported lazily, so the loaders need only pandas):

- `plots`: learning curves, per-term curves, muscle excitation heat maps, episode-length
  box plots (paper 004 Fig. 3);
- `rollout`: deterministic rollouts of a checkpoint with joint angles, pelvis path, IMU and
  foot forces recorded (`rollouts/<name>.npz`), gait-cycle detection;
- `gait`: joint kinematics vs the reference gait (paper 002), pelvis IMU vs reference
  (paper 000 Fig. 8), pelvis path (paper 000 Fig. 7), with RMSE tables;
- `exosuit`: paper 003 Fig. 3 (adaptation per gait sample) and Fig. 4 (timing);
- `sweep`: swept keys and final-return tables of a Hydra multirun;
- `video`: offscreen MP4/GIF of a rollout, muscles coloured by excitation.

A run folder is what `python -m loco.train` writes (README "Where results go"); a sweep
folder is any folder holding run folders below it (e.g. a Hydra `multirun/` date folder).
"""

from loco.analysis.runs import (
    RunFolderError,
    action_names,
    config_table,
    episode_lengths,
    find_runs,
    load_config,
    load_env_info,
    load_eval,
    load_evaluation,
    load_metrics,
    load_milestone_traces,
    load_milestones,
    load_terms,
    milestone_names,
)

__all__ = [
    "RunFolderError",
    "action_names",
    "config_table",
    "episode_lengths",
    "find_runs",
    "load_config",
    "load_env_info",
    "load_eval",
    "load_evaluation",
    "load_metrics",
    "load_milestone_traces",
    "load_milestones",
    "load_terms",
    "milestone_names",
]
