"""Notebooks 01-06 executed headless with papermill as a fresh clone runs them: with their
defaults, no parameters and no training beforehand (each shows a committed agent or run, or a
tiny run it makes in seconds: loco.analysis.examples). Then notebooks 03-06 against tiny real
runs made here (a sac_vec walk with and without the IMU terms, an aip exosuit run, a 4-job
Hydra multirun of sac on Pendulum), plus what those runs write for the analysis: env_info.json
and deterministic rollouts of their checkpoints. (01/02 with parameters run in
tests/analysis/test_analysis.py.)"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, loco_cli, make_cfg, train_in_process

from loco.analysis import examples as E
from loco.analysis import runs as R
from loco.analysis.rollout import load_rollout, record_rollout

needs_nb = pytest.mark.skipif(
    any(importlib.util.find_spec(m) is None for m in ("matplotlib", "papermill", "ipykernel")),
    reason="notebooks run with papermill + ipykernel and draw with matplotlib "
    "(pip install -e '.[dev]')")

WALK = ["+algo=sac_vec", "progress=false", "eval_episodes=1", "frames_per_batch=100",
        "collector.init_random_frames=100", "buffer.batch_size=16", "algo.utd_ratio=0.02",
        "algo.actor.hidden=32", "algo.critic.hidden=32", "eval_every=200",
        "env.max_episode_steps=120", "env.num_worlds=4", "total_frames=200"]
AIP = ["+algo=aip", "progress=false", "algo.hidden=[32,32]", "algo.participants=[1,2]",
       "algo.sessions=2", "env.max_episode_steps=5", "total_frames=20", "checkpoint_every=5",
       "algo.offline.episodes=2", "algo.offline.cycles=30", "algo.eval_samples=3",
       "algo.summary_samples=2"]
SWEEP = ["-m", "+algo=sac", "env=gym", "env.id=Pendulum-v1", "total_frames=300",
         "frames_per_batch=100", "collector.init_random_frames=100", "eval_every=100",
         "eval_episodes=1", "checkpoint_every=0", "progress=false", "algo.hidden=[16,16]",
         "buffer.batch_size=16", "algo.utd_ratio=0.1", "env.max_episode_steps=50",
         "seed=0,1", "algo.lr_actor=0.001,0.0003"]


NOTEBOOKS = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
# figures each notebook draws with its defaults (01: no per-term panel for a Pendulum run)
DEFAULT_FIGURES = {"01_learning_curves": 2, "02_muscle_activation": 2, "03_imu_tracking": 2,
                   "04_gait_kinematics": 3, "05_exosuit_adaptation": 2,
                   "06_sweep_comparison": 2}


def committed_files() -> set[Path]:
    """The files of the agents and the committed runs (a notebook must add none there)."""
    return {p for folder in ("assets/agents", "experiments/runs")
            for p in (ROOT / folder).rglob("*") if p.is_file()}


def test_every_notebook_has_a_default_test():
    assert NOTEBOOKS == sorted(DEFAULT_FIGURES)


TRAINS = {"05_exosuit_adaptation", "06_sweep_comparison"}  # their defaults train first


@needs_nb
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in TRAINS
                                  else n for n in NOTEBOOKS])
def test_notebook_runs_with_its_defaults(tmp_path, monkeypatch, name):
    """Unmodified and without parameters, from another working folder: it says what its
    default shows, draws its figures, and writes nothing into the agents' or the committed
    runs' folders (what it makes goes to a temporary folder, here under tmp_path)."""
    import papermill as pm

    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))  # the kernel's tempfile folders
    (tmp_path / "tmp").mkdir()
    before = committed_files()
    out = tmp_path / f"{name}.ipynb"
    pm.execute_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"), str(out),
                        kernel_name="python3", cwd=str(tmp_path / "tmp"), progress_bar=False)
    text = out.read_text()
    param = "sweep_dir" if name == "06_sweep_comparison" else "run_dir"
    assert f"no {param} given: showing" in text, "the notebook says what its default shows"
    assert text.count('"image/png"') >= DEFAULT_FIGURES[name], "the notebook shows its figures"
    added = sorted(str(p.relative_to(ROOT)) for p in committed_files() - before)
    assert not added, f"written into assets/ or experiments/: {added}"
    made = sorted(p.name for p in (tmp_path / "tmp").glob("loco_*"))
    if name == "01_learning_curves" and E.committed_run() is not None:
        assert "the committed from-scratch run experiments/runs/walk3d_from_rest" in text
        assert not made, made
    else:
        assert len(made) == 1, f"what it made goes to one temporary folder: {made}"


def test_learning_curve_example_without_the_committed_run(tmp_path):
    """Where experiments/runs/ is not in the checkout, notebook 01 trains a tiny demo run."""
    folder, what = E.learning_curve_example(tmp_path, committed=False)
    assert folder.parent == tmp_path and "tiny sac run" in what
    metrics, evals = R.load_metrics(folder), R.load_eval(folder)
    assert metrics["frames"].max() == 1000 and metrics["episode_return"].notna().any()
    assert len(evals) == 5 and evals["wall_time"].notna().all()


def test_committed_run_loads_with_its_learning_curves():
    folder = E.committed_run()
    if folder is None:
        pytest.skip("experiments/runs/walk3d_from_rest is not in this checkout")
    metrics = R.load_metrics(folder)
    assert metrics["episode_return"].notna().any() and R.term_columns(metrics)
    assert len(R.load_eval(folder)) > 0


@pytest.fixture(scope="module")
def walks(tmp_path_factory) -> Path:
    """`<root>/imu` (env=walk_imu, rollout recorded here) and `<root>/no_imu` (env=walk,
    no rollout yet: notebook 03 records it)."""
    root = tmp_path_factory.mktemp("walks")
    train_in_process(make_cfg(*WALK, "env=walk_imu"), root / "imu")
    train_in_process(make_cfg(*WALK, "env=walk"), root / "no_imu")
    record_rollout(root / "imu", max_steps=120)
    return root


@pytest.fixture(scope="module")
def aip_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("aip") / "run"
    train_in_process(make_cfg(*AIP), run)
    return run


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("multirun") / "sweep"
    out = loco_cli("loco.train", *SWEEP, f"hydra.sweep.dir={root}", timeout=240)
    assert out.returncode == 0, out.stderr[-2000:]
    return root


def test_env_info_names_actuators_groups_and_terms(walks, aip_run, sweep):
    info = R.load_env_info(walks / "imu")
    muscles = info["action_names"]
    assert len(muscles) == 22 and muscles[0] == "abd_r" and muscles[-1] == "tib_ant_l"
    assert info["obs_groups"] == {"pelvis": 9, "r_leg": 44, "l_leg": 44, "v_tgt": 242}
    assert {"alive", "imu_roll", "imu_yaw"} <= set(info["reward_terms"])
    assert info["control_dt"] == 0.01 and info["body"] == "gait14dof22musc"
    assert "imu_roll" not in R.load_env_info(walks / "no_imu")["reward_terms"]
    exo = R.load_env_info(aip_run)
    assert exo["action_names"] == ["t1", "d1", "t2", "d2"] and exo["obs_groups"]["observation"] == 5
    gym = json.loads((sweep / "0" / "env_info.json").read_text())
    assert gym["env"] == "GymEnv" and gym["action_names"] == ["a0"] and gym["control_dt"] == 0.05
    assert gym["obs_groups"] == {"observation": 3} and gym["reward_terms"] is None


def test_rollout_of_a_real_checkpoint_is_deterministic(walks, sweep, tmp_path):
    r = load_rollout(walks / "imu")
    n = int(r.lengths[0])
    assert 0 < n <= 120 and r.arrays["qpos"].shape[:2] == (1, n)
    assert r.joint_names[:3] == ["hip_flexion_r", "hip_adduction_r", "knee_angle_r"]
    assert r.action_names == R.load_env_info(walks / "imu")["action_names"]
    for key in ("joints", "ground_xy", "imu_rpy", "grf", "action"):
        assert np.isfinite(r.episode(key)).all(), key
    assert np.abs(r.episode("ground_xy")[0]).max() < 0.05, "starts at the origin"
    # difficulty 1: the target 5 m straight ahead (sink_r), none reached in 1.2 s
    np.testing.assert_allclose(r.episode("target_xy"), np.tile([5.0, 0.0], (n, 1)), atol=0.05)
    assert (r.episode("targets") == 0).all()
    again = record_rollout(walks / "imu", name="again", max_steps=120)
    np.testing.assert_array_equal(load_rollout(again).episode("qpos"), r.episode("qpos"))
    mid = load_rollout(record_rollout(walks / "imu", name="mid", max_steps=5,
                                      env_overrides={"reference_init": 1.0}))
    assert mid.episode("qvel")[0, 0] > 0.5 > abs(r.episode("qvel")[0, 0])  # mid-gait start
    with pytest.raises(R.RunFolderError, match="not a loco MuJoCo task.*env=walk"):
        record_rollout(sweep / "0")
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "config.yaml").write_text((walks / "imu" / "config.yaml").read_text())
    with pytest.raises(R.RunFolderError, match="has no checkpoints/.*loco.train"):
        record_rollout(bare)


@needs_nb
@pytest.mark.parametrize("name, fixture, param, extra", [
    ("03_imu_tracking", "walks", "run_dir", {"max_steps": 120}),
    ("04_gait_kinematics", "walks", "run_dir", {}),
    ("05_exosuit_adaptation", "aip_run", "run_dir", {"samples": 3}),
    ("06_sweep_comparison", "sweep", "sweep_dir", {}),
])
def test_notebook_runs_headless(request, tmp_path, name, fixture, param, extra):
    import papermill as pm

    folder = request.getfixturevalue(fixture)
    if name == "04_gait_kinematics":
        folder = folder / "imu"
    out = tmp_path / f"{name}.ipynb"
    pm.execute_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"), str(out),
                        parameters={param: str(folder), "out_dir": str(tmp_path / "fig"),
                                    **extra},
                        kernel_name="python3", cwd=str(ROOT), progress_bar=False)
    text = out.read_text()
    assert '"image/png"' in text, "the notebook shows its figures"
    pngs = sorted(p.stem for p in (tmp_path / "fig").glob("*.png"))
    expected = {"03_imu_tracking": ["imu_tracking", "pelvis_path"],
                "04_gait_kinematics": ["excitation", "excitation_cycle", "joint_kinematics"],
                "05_exosuit_adaptation": ["exosuit_adaptation", "exosuit_timing"],
                "06_sweep_comparison": ["sweep_curves", "sweep_eval"]}[name]
    assert pngs == expected
    if name == "03_imu_tracking":
        assert (folder / "no_imu" / "rollouts" / "rollout.npz").is_file(), "recorded by 03"
        assert "rmse_roll_deg" in text and "'no_imu'" in text, "both runs compared"
    if name == "05_exosuit_adaptation":
        assert (folder / "rollouts" / "exosuit_timing.npz").is_file()
    if name == "06_sweep_comparison":
        assert "comparing by algo.lr_actor" in text and "[0, 1]" in text
