"""The one self-paced controller (`loco.envs.curriculum.SelfPaced`) and its protocol."""

from __future__ import annotations

import numpy as np
import pytest

from loco.envs.curriculum import SelfPaced, curricula_state, for_evaluation, paced_keys


def test_self_paced_by_mean_steps_down_and_back_up_within_bounds():
    """Mean mode: a window whose mean reaches the target lowers the value by one step (not
    below the floor); one under raise_below raises it (not above start); in between it stays.
    Leftover episodes of a batch are judged at the new value unless afresh."""
    seen = []
    p = SelfPaced(value=0.3, floor=0.0, start=0.3, target=4.0, raise_below=3.0, step=0.1,
                  window=2, afresh=False, apply=seen.append)
    p.observe(np.array([5, 5, 3, 3]))  # down, then 3 is neither >= 4 nor < 3
    assert p.value == pytest.approx(0.2) and p.pending == []
    p.observe(np.array([2, 2]))  # back up
    assert p.value == pytest.approx(0.3)
    p.observe(np.array([1, 1]))  # never above start
    assert p.value == pytest.approx(0.3)
    p.observe(np.full(10, 9.0))  # five windows: 0.3 -> 0 and stays at the floor
    assert p.value == 0.0 and seen[-1] == 0.0 and p.episodes == 18


def test_self_paced_by_rate_judges_the_share_and_starts_afresh():
    """Rate mode: the share of a window reaching the target is compared with rate; after a
    change the episodes not yet judged are dropped (they ran at the old value)."""
    p = SelfPaced(value=1.0, floor=0.5, start=1.0, target=2.0, rate=0.5, step=0.25, window=4)
    p.observe(np.array([3.0, 3.0, 0.0, 0.0, 9.0, 9.0]))  # 2 of 4 pass: down, the 9s dropped
    assert p.value == pytest.approx(0.75) and p.pending == []
    p.observe(np.array([3.0, 0.0, 0.0, 0.0]))  # 1 of 4: stays
    assert p.value == pytest.approx(0.75)
    state = p.state_dict()
    q = SelfPaced(value=1.0, floor=0.5, start=1.0, target=2.0, rate=0.5, step=0.25, window=4)
    q.load_state_dict({**state, "pending": [5.0]})
    assert q.value == pytest.approx(0.75) and q.episodes == 10 and q.pending == [5.0]
    q.load_state_dict({"value": 7.0})  # clipped to [floor, start]
    assert q.value == 1.0 and q.metrics() == {"value": 1.0}
    for bad in ({"step": 0.0}, {"window": 0}, {"rate": 0.3, "raise_below": 0.4},
                {"rate": 1.5}):
        with pytest.raises(ValueError):
            SelfPaced(**{"value": 1.0, "floor": 0.0, "start": 1.0, "target": 1.0, **bad})


def test_checkpoint_state_of_either_format_and_training_only_keys():
    """A checkpoint's curricula by name, or the keys older checkpoints wrote; evaluations
    drop the self-paced schedules and per-episode draws, the rest of the config kept."""
    assert curricula_state({"curricula": {"assist": {"value": 0.2}}}) == {
        "assist": {"value": 0.2}}
    assert curricula_state({"assist_scale": 0.4, "blend_lo": 0.1, "blend_episodes": 3,
                            "blend_pending": [1.0]}) == {
        "assist": {"value": 0.4}, "start": {"value": 0.1, "episodes": 3, "pending": [1.0]}}
    assert curricula_state({}) == {}
    env = {"assist": {"scale": 0.5, "adapt": {"target_m": 3}, "draw": [0, 1]},
           "reference_init_blend_adapt": {"target_m": 3}, "reference_init": 1.0}
    assert paced_keys(env) == ["env.assist.adapt", "env.reference_init_blend_adapt"]
    ev = for_evaluation(env)
    assert ev == {"assist": {"scale": 0.5}, "reference_init": 1.0}
    assert "adapt" in env["assist"]  # the training config is untouched


def test_every_env_key_has_one_documented_default_and_docs_config_md_is_current():
    """Each field of each env schema has a docstring; docs/config.md is what the schema
    generates (regenerate: python -m loco.envs.config > docs/config.md)."""
    from dataclasses import fields

    from conftest import ROOT

    from loco.envs import config

    for schema in [*config.SCHEMAS.values(), config.StartConfig, config.ImitationConfig,
                   config.AssistConfig, config.AssistAdaptConfig,
                   config.StartCurriculumConfig, config.HeadingCurriculumConfig,
                   config.RewardConfig]:
        docs = config.field_docs(schema)
        assert not [f.name for f in fields(schema) if f.name not in docs], schema.__name__
    assert (ROOT / "docs" / "config.md").read_text() == config.markdown()
