"""The Hydra entry point: algo selection, config errors, env id errors, config diffs."""

from __future__ import annotations

import pytest
from conftest import loco_cli, make_cfg
from omegaconf import OmegaConf

from loco.envs.gym import check_gym_id
from loco.loop.config import (
    ConfigMismatchError,
    available_algos,
    check_same_config,
    config_diff,
    resolve_device,
)


def test_no_algo_lists_available_algos(tmp_path):
    proc = loco_cli("loco.train", cwd=tmp_path)
    assert proc.returncode == 2
    assert "+algo=" in proc.stderr
    for name in ("sac", "ddpg", "ppo"):
        assert name in proc.stderr
    assert not (tmp_path / "runs").exists(), "no run folder for a command that did nothing"


def test_algos_are_config_files():
    assert {"sac", "ddpg", "ppo"} <= set(available_algos())


def test_unknown_algo_and_unknown_key_are_named(tmp_path):
    proc = loco_cli("loco.train", "+algo=nope", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == [
        "loco.train: +algo=nope: there is no conf/algo/nope.yaml; choose one of "
        + ", ".join(available_algos())]
    proc = loco_cli("loco.train", "-m", "+algo=sac", "env=gym,walkk", cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "env=walkk: there is no conf/env/walkk.yaml" in proc.stderr
    assert not (tmp_path / "runs").exists() and not (tmp_path / "multirun").exists()
    proc = loco_cli("loco.train", "+algo=sac", "total_framez=10", cwd=tmp_path)
    assert proc.returncode != 0 and "total_framez" in proc.stderr


def test_algo_config_sets_top_level_defaults():
    cfg = make_cfg("+algo=ppo")
    assert cfg.frames_per_batch == 2048 and cfg.algo.name == "ppo"
    cfg = make_cfg("+algo=ppo", "frames_per_batch=64")
    assert cfg.frames_per_batch == 64, "command-line overrides beat the algo file"


def test_bad_gym_id_suggests_close_matches():
    with pytest.raises(ValueError, match="Pendulum-v1"):
        check_gym_id("Pendulum-v7")
    check_gym_id("Hopper-v5")


def test_config_diff_names_keys_and_ignores_resumable_ones():
    a = OmegaConf.create({"seed": 0, "algo": {"lr": 1.0}, "total_frames": 10})
    b = OmegaConf.create({"seed": 0, "algo": {"lr": 2.0}, "total_frames": 99})
    assert config_diff(a, b) == ["algo.lr: 1.0 -> 2.0"]
    with pytest.raises(ConfigMismatchError, match="algo.lr"):
        check_same_config(a, b, "checkpoint")
    check_same_config(a, OmegaConf.merge(a, {"total_frames": 5}), "checkpoint")


def test_device_auto_and_cuda_error():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type in ("cpu", "cuda")
    import torch

    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="CUDA is not available"):
            resolve_device("cuda")


def test_obs_norm_stats_are_shared_through_env_state():
    import torch

    from loco.envs import env_state, make_env

    cfg = make_cfg("+algo=sac", "env.obs_norm=true", "env.obs_norm_steps=500").env
    env = make_env(cfg, seed=0)
    state = env_state(env)
    assert (state["transforms.3.scale"] > 0.1).all() and state["transforms.3.loc"].abs().sum() > 0
    raw_env = make_env(make_cfg("+algo=sac").env, seed=7)
    env.set_seed(7)
    raw = raw_env.reset()["observation"]
    normed = env.reset()["observation"]
    expected = (raw - state["transforms.3.loc"]) / state["transforms.3.scale"]
    torch.testing.assert_close(normed, expected)
    worker = make_env(cfg, seed=1, env_state=state)  # as a collector process builds it
    for key, value in env_state(worker).items():
        assert (value == state[key]).all(), f"{key} differs in the worker env"


def test_resume_may_change_only_the_stages_not_started_yet():
    stages = [{"name": "p0", "frames": 100}, {"name": "agg", "frames": 200},
              {"name": "ref", "frames": 100, "freeze_observers": True}]
    old = OmegaConf.create({"algo": {"stages": stages}})

    def with_stages(new):
        return OmegaConf.create({"algo": {"stages": new}})

    changed_last = stages[:2] + [{"name": "ref", "frames": 100, "freeze_observers": False}]
    changed_first = [{"name": "p0", "frames": 150}] + stages[1:]
    appended = stages + [{"name": "ref2", "frames": 50}]
    for frames in (100, 250, 300):  # p0 done / inside agg / exactly at agg's end
        assert config_diff(old, with_stages(changed_last), frames) == []
        assert config_diff(old, with_stages(appended), frames) == []
        assert config_diff(old, with_stages(stages[:2]), frames) == []  # ref dropped
        assert config_diff(old, with_stages(changed_first), frames)
    assert config_diff(old, with_stages(changed_last), 301)  # ref has started
    assert config_diff(old, with_stages(changed_last)) and not config_diff(
        old, with_stages(appended))  # frames unknown: appending only


def test_keys_added_since_a_run_started_at_their_off_default_are_not_differences():
    old = OmegaConf.create({"algo": {"lr": 1.0}})
    assert config_diff(old, OmegaConf.create({"algo": {"lr": 1.0, "warmup": 0,
                                                       "prior": None}})) == []
    assert config_diff(old, OmegaConf.create({"algo": {"lr": 1.0, "warmup": 5}})) == [
        "algo.warmup: '<missing>' -> 5"]


# ---- bad input: one line naming the key or file and the fix, exit 2, no run folder ----

def test_a_bad_value_is_one_line_and_leaves_no_run_folder(tmp_path):
    run_dir = tmp_path / "run"
    proc = loco_cli("loco.train", "+algo=sac", "env=gym", "total_frames=abc",
                    f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("loco.train: total_frames='abc': not a whole number")
    assert "Traceback" not in proc.stderr
    assert not run_dir.exists()
    proc = loco_cli("loco.train", "+algo=sac", "env=stand", "env.body=nope",
                    f"hydra.run.dir={run_dir}", cwd=tmp_path)  # found once the env is built
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.strip().splitlines()[-1].startswith(
        "loco.train: env.body=nope: no such body; choose one of")
    assert not run_dir.exists()


def test_frames_per_batch_must_be_whole_steps_of_every_world():
    from loco.loop.config import ConfigValueError, check_values

    cfg = OmegaConf.create({"frames_per_batch": 200, "env": {"num_worlds": 3}})
    with pytest.raises(ConfigValueError, match="frames_per_batch=200 is not a multiple of "
                                               "env.num_worlds=3; use frames_per_batch=198"):
        check_values(cfg)
    check_values(OmegaConf.create({"frames_per_batch": 201, "env": {"num_worlds": 3}}))


def test_resume_of_a_missing_folder_or_a_changed_fixed_key_is_one_line(tmp_path, monkeypatch,
                                                                        capsys):
    """Checked before Hydra makes any folder."""
    import sys

    from loco import train

    missing = tmp_path / "nope"
    for args, says in (([f"resume={missing}"], "no config.yaml there"),
                       ([f"resume={tmp_path}", "algo.gamma=0.5"], "on resume only")):
        if "algo.gamma=0.5" in args:
            (tmp_path / "config.yaml").write_text("seed: 0\n")
        monkeypatch.setattr(sys, "argv", ["loco.train", *args])
        with pytest.raises(SystemExit) as e:
            train.main()
        assert e.value.code == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and says in err, err
    assert not missing.exists()
    assert "algo.gamma=0.5" in err


def test_a_damaged_last_checkpoint_falls_back_to_the_one_before_and_says_so(tmp_path):
    import torch

    from loco.loop import checkpoint as ckpt

    d = tmp_path / "checkpoints"
    for frames in (100, 200):
        ckpt.save_file({"loco_checkpoint": ckpt.FORMAT, "frames": frames}, d / "last.pt",
                       keep_previous=True)
    data = (d / "last.pt").read_bytes()
    (d / "last.pt").write_bytes(data[: len(data) // 2])  # a copy cut short
    with pytest.warns(UserWarning, match=r"last.pt cannot be read .* resuming from the "
                                         r"checkpoint before it, .*last_previous.pt \(frame 100"):
        path, payload = ckpt.latest(d)
    assert payload["frames"] == 100
    (d / "last_previous.pt").unlink()
    with pytest.raises(ckpt.CheckpointError, match=r"last.pt cannot be read"):
        ckpt.latest(d)
    del torch


def test_an_unknown_body_lists_the_bodies_and_a_broken_yaml_names_its_line(tmp_path):
    from loco.envs.body import BodySpecError
    from loco.envs.tasks.base import load_task_body

    with pytest.raises(BodySpecError, match=r"env.body=nope: no such body; choose one of "
                                            r"\[.*'gait14dof22musc'"):
        load_task_body({"body": "nope"})
    bad = tmp_path / "mine.yaml"
    bad.write_text("name: mine\njoints: [a, b\nmuscles: {}\n")
    with pytest.raises(BodySpecError, match=r"mine.yaml: not valid YAML at line \d"):
        load_task_body({"body": str(bad)})


def test_a_nan_observation_is_named_as_the_observation():
    import torch
    from tensordict import TensorDict

    from loco.loop.guards import NonFiniteError, check_batch_finite

    obs = torch.ones(4, 3)
    obs[1, 0] = float("nan")
    batch = TensorDict(episode_reward=obs.sum(-1, keepdim=True), observation=obs,
                       action=torch.zeros(4, 2), batch_size=[4])
    with pytest.raises(NonFiniteError, match="'observation'"):
        check_batch_finite(batch, 4)
