"""The env piece presets (conf/env/{start,imitation,curriculum,reward,assist}/) compose onto
the task's typed config and build a stepping env; what each one sets is what it says."""

from __future__ import annotations

import pytest
from conftest import make_cfg
from omegaconf import OmegaConf

from loco.envs import make_env
from loco.paths import conf_dir

PRESETS = [f"{group}={p.stem}" for group in ("start", "imitation", "curriculum", "reward",
                                             "assist")
           for p in sorted((conf_dir() / "env" / group).glob("*.yaml"))]
PLUS = {"imitation", "curriculum", "assist"}  # off by default: added with +


@pytest.mark.parametrize("preset", PRESETS)
def test_each_preset_composes_and_builds(preset):
    group = preset.split("=")[0]
    # a start curriculum needs start ranges, the heading curriculum targets at headings
    extra = ({"curriculum=heading_to_full": ["env.difficulty=2"]}.get(preset, ["env/start=push"])
             if group == "curriculum" else [])
    over = f"{'+' if group in PLUS else ''}env/{preset}"
    task = {"reward=amputee_imitation": "amputee_walk",  # the task whose state has its terms
            "reward=l2m2019_osim": "walk_l2m2019"}.get(preset, "walk")
    cfg = make_cfg("+algo=sac_vec", f"env={task}", "env.num_worlds=2", *extra, over)
    env = make_env(OmegaConf.to_container(cfg.env, resolve=True), seed=0)
    env.rollout(3, break_when_any_done=False)
    env.close()


def test_presets_set_what_they_say():
    push = make_cfg("+algo=sac_vec", "env=walk", "env/start=push",
                    "+env/curriculum=speed_to_rest").env
    assert push.reference_init == 1.0 and push.reference_init_vel_blend is False
    assert push.reference_init_blend_adapt.paces == "velocity"
    assert push.reference_init_blend_adapt.judge_at == [0.0, 0.25]
    plain = make_cfg("+algo=sac_vec", "env=walk").env
    assert plain.reference_init == 0.0 and plain.reference_init_blend_adapt is None
    assert list(plain.reward.terms) == ["alive", "footstep", "velocity_cost", "effort_cost"]
    swapped = make_cfg("+algo=sac_vec", "env=walk", "env/reward=gait_imitation").env
    assert list(swapped.reward.terms) == ["stand_alive", "imitation_pos", "imitation_vel"]


def test_a_term_of_another_task_is_named_with_the_fix():
    """`distance` (AmputeeWalk's) on Walk: one line naming the term and what it reads."""
    from loco.envs.gym_task import load_env_config

    cfg = load_env_config("walk", num_worlds=1, reward={"terms": {"distance": 1.0}})
    env = make_env(cfg, seed=0)
    with pytest.raises(KeyError, match=r"env.reward.terms.distance: the term reads 'pelvis_dx'"):
        env.rollout(2)
