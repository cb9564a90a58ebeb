"""Each headline result is one `+experiment=` config (conf/experiment/): its stages'
configs equal the committed runs' configs (experiments/configs/) but for the differences
listed here with their reasons, and every stage's env builds and steps."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import torch
from conftest import ROOT, make_cfg
from omegaconf import OmegaConf

from loco.envs import make_env
from loco.loop.config import flatten, schema_defaults
from loco.loop.run import eval_env_config
from loco.loop.stages import stage_config, stage_list

COMMITTED = ROOT / "experiments" / "configs"
# Differences every experiment has from the runs that made its figures.
ALWAYS = {
    "progress": "the runs were launched by scripts with the bar off; a user gets the bar",
    "total_frames": "a run's last session's budget; a stage ends where the chain's next "
                    "link took its modules (stages count frames across the whole run)",
    "resume": "the runs were resumed; the experiment is one command",
    "algo.pretrained": "the chain's links named the previous link's snapshot file; a stage "
                       "names the previous stage's (checkpoints/stage_<k>_<name>.pt)",
    "stages": "the stage list itself",
}
TORSION = {  # the edited scene file outside the repo, replaced by the key that sets it
    "env.mjcf": "runs/torsion/gait14dof22musc_et_torsion.xml -> null",
    "env.foot_contact": "null -> the torsional friction that file had",
    "env.foot_contact.condim": "(same)", "env.foot_contact.friction": "(same)",
}
INTENTIONAL = {
    "walk3d_from_rest": {k: {"resume"} if k in (0, 8) else set() for k in range(12)}
    | {k: set(TORSION) - {"env.foot_contact"} for k in (9, 10)}
    | {11: set(TORSION)},
    "stand_paper004": {0: {"resume", "checkpoint.buffer",  # the default was false then
                           "algo.stages",  # the committed run went on to a worse refine4
                           # LayerNorm in the critics: the chain had none; one of two
                           # runs without it diverged (experiments/README.md)
                           "algo.critic_layer_norm"}},
    "amputee_rsi": {0: {"resume", "checkpoint.buffer",  # (PPO keeps no replay buffer)
                        # keys added to the code since, at the values the run had:
                        "buffer.gamma", "buffer.n_steps"}},
}


def _differences(committed: Path, cfg) -> set[str]:
    """Keys whose values differ; a key the committed run lacks (added to the code since)
    counts only when it is not at its off or schema default."""
    a, b = flatten(OmegaConf.load(committed)), flatten(cfg)
    known = schema_defaults(cfg)
    return {k for k in set(a) | set(b)
            if a.get(k, "<missing>") != b.get(k, "<missing>")
            and not (k not in a and (b.get(k) in (None, 0, False, [], {})
                                     or (k in known and b[k] == known[k])))}


@pytest.mark.parametrize("name", sorted(INTENTIONAL))
def test_each_stage_is_the_committed_run_but_for_the_listed_differences(name):
    cfg = make_cfg(f"+experiment={name}")
    files = sorted((COMMITTED / name).glob("*.yaml"))
    stages = stage_list(cfg)
    assert len(files) == max(1, len(stages))
    for k, path in enumerate(files):
        if stages:
            assert path.stem.split("_", 1)[1] == stages[k].name
        got = _differences(path, stage_config(cfg, k, Path("run")) if stages else cfg)
        listed = {key for key in got if key.split(".")[0] in ALWAYS or key in ALWAYS}
        assert got - listed == INTENTIONAL[name][k] - set(ALWAYS), path.name


def test_the_planar_experiment_is_the_first_stages_of_the_3d_one():
    planar, walk3d = (make_cfg(f"+experiment={n}") for n in ("walk_planar_from_standing",
                                                             "walk3d_from_rest"))
    n = len(planar.stages)
    assert OmegaConf.to_container(walk3d.stages)[:n] == OmegaConf.to_container(planar.stages)
    for k in range(n):
        a, b = (stage_config(c, k, Path("run")) for c in (planar, walk3d))
        for c in (a, b):
            c.total_frames, c.stages = 0, []
        assert a == b


@pytest.mark.parametrize("name", ["walk3d_from_rest", "amputee_rsi", "stand_paper004",
                                  "exosuit_surrogate",
                                  # its 24 envs: with the long checks (the run through
                                  # all its stages builds them too)
                                  pytest.param("amputee_walk_from_rest",
                                               marks=pytest.mark.slow)])
def test_every_stage_env_builds_and_steps(name):
    """What each stage trains in and evaluates in builds (bodies, scenes, assists,
    curricula) and steps."""
    cfg = make_cfg(f"+experiment={name}")
    for k in range(max(1, len(stage_list(cfg)))):
        st = stage_config(cfg, k, Path("run")) if cfg.stages else cfg
        env_cfg = OmegaConf.to_container(st.env, resolve=True)
        train = dict(env_cfg)
        if "num_worlds" in train:
            train["num_worlds"] = min(2, train["num_worlds"])
        for each in (train, eval_env_config(env_cfg, st)):
            env = make_env(each, seed=0)
            td = env.rollout(3, break_when_any_done=False)
            assert torch.isfinite(td["next", "reward"]).all()
            env.close()


def test_the_exosuit_experiment_is_the_aip_recipe_over_three_seeds():
    from hydra import compose, initialize_config_dir

    from loco.paths import conf_dir

    assert make_cfg("+experiment=exosuit_surrogate") == make_cfg("+algo=aip")
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        hc = compose("config", overrides=["+experiment=exosuit_surrogate"],
                     return_hydra_config=True)
    assert str(hc.hydra.sweeper.params.seed) == "0,1,2"


@pytest.mark.parametrize(("name", "body"), [
    ("walk3d_from_rest", "gait14dof22musc_et"),
    pytest.param("amputee_walk_from_rest", "transfemoral_amputee_et", marks=pytest.mark.slow),
])
def test_the_walker_experiments_run_through_all_their_stages(name, body, tmp_path,
                                                              monkeypatch):
    """Each walker experiment with every stage cut to 100 frames (tiny networks, short
    evaluations) runs end to end in one call: for the 3D walker the planar stages and the
    hand-over to the 3D body under the assist; for both the assist lowered, the new
    imitation_speed head and the start curricula."""
    from conftest import train_in_process

    import loco.loop.run as run_module

    cfg = make_cfg(f"+experiment={name}", "progress=false", "frames_per_batch=100",
                   "env.num_worlds=2", "eval_every=0", "checkpoint_every=0",
                   "algo.actor.hidden=16", "algo.critic.hidden=16", "buffer.batch_size=4",
                   "algo.utd_ratio=0.02", "collector.init_random_frames=100")
    OmegaConf.set_struct(cfg, False)
    for st in cfg.stages:
        st.frames, st.milestone_episodes = 100, 1
    cfg.total_frames = 100 * len(cfg.stages)
    monkeypatch.setattr(run_module, "_max_steps", lambda cfg: 20)
    run = train_in_process(cfg, tmp_path)
    assert run.frames == 1200
    rows = pd.read_csv(tmp_path / "stages.csv")
    assert rows.stage.tolist() == [st.name for st in cfg.stages]
    last = torch.load(tmp_path / "checkpoints" / "stage_11_from_rest.pt", weights_only=True)
    assert last["stage_config"]["env"]["body"] == body
    assert last["stage_config"]["env"]["reference_init_blend_adapt"]["judge_at"] == [0.0, 0.25]
    assert last["stage_config"]["env"]["assist"]["scale"] == 0.0


ABLATION = {  # each arm against the agent's own config (assets/agents/walk3d_from_rest)
    "walk3d_finetune": {"algo.pretrained": "the agent's modules", "total_frames": "the budget",
                        "algo.critic_warmup_frames": "critic-only updates first (new heads)",
                        "env.physics_threads": "a key added to the code since (default 1)",
                        "env.target_reach_m": "a key added to the code since (default null)",
                        "algo.anchor_weight": "a key added to the code since (default null)",
                        "env.target_heading_adapt": "a key added to the code since "
                        "(default null)",
                        "env.reference_init_blend_adapt.start": "the pacer begins at rest, "
                        "where the agent's ended"},
}
ABLATION["walk3d_imu"] = ABLATION["walk3d_finetune"] | {
    f"env.reward.terms.imu_{a}": "the Eq. 10 term" for a in ("roll", "pitch", "yaw")}


def test_the_imu_ablation_arms_are_the_walkers_last_stage_from_the_agent():
    """Both arms train the registered walker on in the setting it ended in: its config
    (its last stage's, the figure's evaluation) but for the listed keys."""
    agent = flatten(OmegaConf.load(ROOT / "assets" / "agents" / "walk3d_from_rest" /
                                   "config.yaml"))
    last = flatten(stage_config(make_cfg("+experiment=walk3d_from_rest"), 11, Path("run")))
    for name, listed in ABLATION.items():
        cfg = make_cfg(f"+experiment={name}")
        ours = flatten(cfg)
        assert {k for k in set(agent) | set(ours)
                if agent.get(k, "<missing>") != ours.get(k, "<missing>")} == set(listed), name
        assert cfg.algo.pretrained == "agent:walk3d_from_rest"
        assert {k for k in set(last) | set(ours) if last.get(k) != ours.get(k)} == (
            set(listed) - {"env.physics_threads", "env.target_reach_m", "algo.anchor_weight",
                           "env.target_heading_adapt"}
            | {"stages", "eval_env.init_noise", "eval_env.reference_init"}), name


def test_the_imu_arm_adds_its_three_heads_to_the_agents_critic(tmp_path, capsys):
    """The IMU arm starts from the agent: the actor as it was, the critic's five heads
    carried over by name and the three IMU heads new; one short batch trains."""
    from conftest import train_in_process

    from loco.agents import checkpoint_file

    cfg = make_cfg("+experiment=walk3d_imu", "progress=false", "frames_per_batch=50",
                   "total_frames=50", "env.num_worlds=2", "eval_every=0",
                   "checkpoint_every=0", "buffer.batch_size=2", "algo.utd_ratio=0.02")
    run = train_in_process(cfg, tmp_path)
    assert run.frames == 50
    out = capsys.readouterr().out
    assert "pretrained from agent:walk3d_from_rest" in out
    saved = torch.load(tmp_path / "checkpoints" / "last.pt", weights_only=False)
    agent = torch.load(checkpoint_file("walk3d_from_rest"), weights_only=False)
    terms = list(saved["config"]["env"]["reward"]["terms"])
    assert terms[-3:] == ["imu_roll", "imu_pitch", "imu_yaw"]
    assert saved["modules"]["actor"].keys() == agent["modules"]["actor"].keys()


def test_the_student_is_the_walkers_setting_with_the_field_and_a_teacher():
    """walk3d_student trains in walk3d_finetune's setting but for the distillation keys and
    the observed target field."""
    base, student = (flatten(make_cfg(f"+experiment={n}"))
                     for n in ("walk3d_finetune", "walk3d_student"))
    assert {k for k in set(base) | set(student) if base.get(k) != student.get(k)} == {
        "algo.name", "algo.recipe", "algo.pretrained", "algo.teacher", "algo.teacher_frames",
        "algo.distill_updates", "algo.distill_batch", "algo.distill_lr", "algo.noise_std",
        "env.obs_exclude"}
    assert student["algo.teacher"] == "agent:walk3d_from_rest" and student["env.obs_exclude"] == []


def test_the_dagger_student_is_the_student_with_dagger_rounds():
    """walk3d_student_dagger is walk3d_student with DAgger rounds after Eq. 17."""
    base, dagger = (flatten(make_cfg(f"+experiment={n}"))
                    for n in ("walk3d_student", "walk3d_student_dagger"))
    assert {k for k in set(base) | set(dagger) if base.get(k) != dagger.get(k)} == {
        "algo.dagger_rounds", "algo.dagger_frames", "algo.dagger_updates"}
    assert dagger["algo.dagger_rounds"] > 0


def test_the_steering_run_is_the_walkers_setting_at_difficulty_2_with_the_field():
    """walk3d_steer trains the agent on in walk3d_finetune's setting but for the observed
    field, the targets at +-90 deg reached within 1 m, Eq. 13's term and its budget."""
    base, steer = (flatten(make_cfg(f"+experiment={n}"))
                   for n in ("walk3d_finetune", "walk3d_steer"))
    assert {k for k in set(base) | set(steer) if base.get(k) != steer.get(k)} == {
        "env.obs_exclude", "env.difficulty", "env.target_reach_m",
        "env.reward.terms.velocity_deviation", "total_frames"}
    assert steer["algo.pretrained"] == "agent:walk3d_from_rest"


def test_the_field_blind_agent_loads_into_a_run_that_observes_the_field():
    """The walker saw no target field; loaded into a run that observes it (the field sits
    between its groups, before the gait clock) its actor acts as the agent's whatever the
    field holds: the field's columns start at zero weight where the field sits."""
    from tensordict import TensorDict

    from loco.agents import checkpoint_file
    from loco.algos import sac_vec
    from loco.envs import make_env
    from loco.loop.env_info import env_info
    from loco.objectives.distill import without_field

    blind, seeing = (make_cfg("+experiment=walk3d_finetune", *extra, "env.num_worlds=1")
                     for extra in ((), ("env.obs_exclude=[]",)))
    nets = {}
    for name, cfg in (("blind", blind), ("seeing", seeing)):
        env = make_env(cfg.env)
        groups = env_info(env)["obs_groups"]
        modules = sac_vec.build(cfg, env)
        loss = sac_vec.make_loss(cfg, modules, env)
        env.close()
        sac_vec.load_pretrained(cfg.algo.pretrained, modules, loss, groups)
        nets[name] = modules["actor"], groups
    names = list(nets["seeing"][1])
    added = [g for g in names if g not in nets["blind"][1]]
    assert added == ["v_tgt"] and names.index("v_tgt") < len(names) - 1  # not appended
    at = sum(nets["seeing"][1][g] for g in names[:names.index("v_tgt")])
    width = nets["seeing"][1]["v_tgt"]
    torch.manual_seed(0)
    obs = torch.randn(4, sum(nets["seeing"][1].values()))
    agent = torch.load(checkpoint_file("walk3d_from_rest"), weights_only=False)
    nets["blind"][0].load_state_dict(agent["modules"]["actor"])
    with torch.no_grad():
        ref = nets["blind"][0](TensorDict(
            observation=without_field(obs, at, width), batch_size=[4]))
        for scale in (0.0, 5.0):
            field = obs.clone()
            field[:, at:at + width] *= scale
            out = nets["seeing"][0](TensorDict(observation=field, batch_size=[4]))
            torch.testing.assert_close(out["loc"], ref["loc"])
