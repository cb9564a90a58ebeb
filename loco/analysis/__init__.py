"""Analysis of run folders: tidy DataFrames (`loco.analysis.runs`) and the papers' figures
(`loco.analysis.plots`, matplotlib imported lazily so the loaders need only pandas).

A run folder is what `python -m loco.train` writes (README "Where results go"); a sweep
folder is any folder holding run folders below it (e.g. a Hydra `multirun/` date folder).
"""

from loco.analysis.runs import (
    RunFolderError,
    episode_lengths,
    find_runs,
    load_config,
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
    "episode_lengths",
    "find_runs",
    "load_config",
    "load_eval",
    "load_evaluation",
    "load_metrics",
    "load_milestone_traces",
    "load_milestones",
    "load_terms",
    "milestone_names",
]
