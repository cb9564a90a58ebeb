"""`env_info.json`: what a run's env is made of, written into the run folder when the run
builds its first env (`Run.make_env`), so analyses can name things without rebuilding it.

Keys: ``env`` (class name), ``action_names`` (MuJoCo actuator names for the loco tasks:
muscles end in ``_r``/``_l``; the exosuit's ``t1, d1, t2, d2``; ``a<i>`` otherwise),
``obs_groups`` ({group: size}: the task's groups, or the observation spec's keys),
``reward_terms`` (names, None for a scalar reward), ``control_dt`` (s per env step, None
when unknown), and for the MuJoCo tasks ``body``, ``joints`` and ``muscles``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from torchrl.envs import EnvBase

FILE = "env_info.json"
EXOSUIT_ACTIONS = ["t1", "d1", "t2", "d2"]  # paper 003 Eq. 2, % of the gait cycle


def _spec_sizes(env: EnvBase) -> dict[str, int]:
    """{key: values per world} of the observation spec's leaf tensors (excluding counters)."""
    spec, batch = env.observation_spec, len(env.batch_size)
    out: dict[str, int] = {}
    for key in spec.keys(include_nested=True, leaves_only=True):
        name = "/".join(key) if isinstance(key, tuple) else str(key)
        if name in ("step_count", "episode_reward", "episode_reward_terms"):
            continue
        out[name] = int(math.prod(spec[key].shape[batch:]))
    return out


def env_info(env: EnvBase) -> dict[str, Any]:
    """The dict written to `env_info.json` (module docs) for any loco env."""
    import mujoco

    base = getattr(env, "base_env", env)
    n_act = int(math.prod(env.action_spec.shape[len(env.batch_size):]))
    info: dict[str, Any] = {"env": type(base).__name__, "action_names": None,
                            "obs_groups": None, "reward_terms": None, "control_dt": None}
    task = getattr(base, "task", None)
    if task is not None and getattr(task, "model", None) is not None:
        m = task.model
        info["action_names"] = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i)
                                for i in range(m.nu)]
        info["obs_groups"] = dict(task.group_sizes)
        info["control_dt"] = float(task.control_dt)
        body = task.body
        info.update(body=body.name, joints=list(body.joints), muscles=list(body.muscles))
    else:
        info["obs_groups"] = _spec_sizes(env)
        if type(base).__name__ == "ExosuitEnv":
            info["action_names"] = EXOSUIT_ACTIONS
        dt = getattr(getattr(getattr(base, "_env", None), "unwrapped", None), "dt", None)
        info["control_dt"] = float(dt) if dt is not None else None
    if info["action_names"] is None or len(info["action_names"]) != n_act:
        info["action_names"] = [f"a{i}" for i in range(n_act)]
    names = getattr(base, "reward_term_names", None)
    info["reward_terms"] = list(names) if names is not None else None
    return info


def write_env_info(run_dir: Path, env: EnvBase) -> Path:
    """Write `<run_dir>/env_info.json` (see module docs); returns its path."""
    path = Path(run_dir) / FILE
    path.write_text(json.dumps(env_info(env), indent=1) + "\n")
    return path
