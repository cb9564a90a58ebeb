"""loco.analysis: loaders and figures from a tiny real run (and a two-seed sweep made from
it), per-term figures from known data, clear errors on folders that lack a file, and the
notebooks executed headless with papermill against the tiny run."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT, make_cfg, train_in_process

from loco.analysis import plots as P
from loco.analysis import runs as R

needs_mpl = pytest.mark.skipif(importlib.util.find_spec("matplotlib") is None,
                               reason="loco.analysis.plots draws with matplotlib (not installed)")

STAGES = ("algo.stages=[{name: p0, kind: train_policy, policy: 0, frames: 200, random_frames: "
          "100}, {name: p1, kind: train_policy, policy: 1, frames: 200}, {name: agg, kind: "
          "aggregate, frames: 200}]")
TINY = ["+algo=ddpg_coord", "env=gym", "total_frames=600", "frames_per_batch=100",
        "eval_every=200", "eval_episodes=1", "algo.milestone_episodes=3", "progress=false",
        "buffer.batch_size=32", "algo.policy_hidden=[16]", "algo.critic_hidden=[32]", STAGES]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    """`<sweep>/0` is a real tiny ddpg_coord run on Pendulum; `<sweep>/1` is a copy posing as
    seed 1 (returns shifted), laid out like a Hydra multirun (with a `.hydra/` folder)."""
    root = tmp_path_factory.mktemp("sweep")
    train_in_process(make_cfg(*TINY, "seed=0"), root / "0")
    shutil.copytree(root / "0", root / "1")
    cfg = (root / "1" / "config.yaml").read_text()
    (root / "1" / "config.yaml").write_text(cfg.replace("\nseed: 0\n", "\nseed: 1\n"))
    (root / "1" / ".hydra").mkdir()
    (root / "1" / ".hydra" / "config.yaml").write_text(cfg)
    m = pd.read_csv(root / "1" / "metrics.csv")
    m["episode_return"] += 100.0
    m["wall_time"] *= 1.5
    m.to_csv(root / "1" / "metrics.csv", index=False)
    return root


@pytest.fixture
def terms_run(tmp_path) -> Path:
    """A run folder with known per-term metrics (what the loco tasks log), no training."""
    run = tmp_path / "terms"
    run.mkdir()
    (run / "config.yaml").write_text("seed: 3\nalgo:\n  name: fake\n")
    frames = np.arange(100, 1001, 100)
    pd.DataFrame({"frames": frames, "wall_time": frames / 100.0,
                  "episode_return": frames * 0.1, "term_alive": frames * 0.2,
                  "term_effort": -frames * 0.05}).to_csv(run / "metrics.csv", index=False)
    return run


def is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---- loaders ---------------------------------------------------------------------------
def test_find_runs_single_and_sweep(sweep):
    assert list(R.find_runs(sweep / "0")) == ["0"]
    assert list(R.find_runs(sweep)) == ["0", "1"], ".hydra/config.yaml is not a run"


def test_metrics_eval_milestones_are_tidy_with_config_columns(sweep):
    m = R.load_metrics(sweep)
    assert set(m.run) == {"0", "1"}
    assert m.groupby("run").frames.apply(list).tolist() == [list(range(100, 601, 100))] * 2
    assert dict(m.groupby("run").seed.first()) == {"0": 0, "1": 1}
    assert (m["algo.name"] == "ddpg_coord").all() and (m["env.id"] == "Pendulum-v1").all()
    only = R.load_metrics(sweep, config=["seed"])
    assert "seed" in only and "algo.name" not in only
    assert "run" in R.load_metrics(sweep, config=False) and "seed" not in R.load_metrics(
        sweep, config=False)
    e = R.load_eval(sweep / "0")
    assert e.frames.tolist() == [200, 400, 600] and e.wall_time.notna().all()
    ms = R.load_milestones(sweep)
    assert ms[ms.run == "0"].milestone.tolist() == ["00_p0", "01_p1", "02_agg"]
    assert R.config_table(sweep).seed.tolist() == [0, 1]


def test_milestone_traces_and_episode_lengths(sweep):
    assert R.milestone_names(sweep / "0") == ["00_p0", "01_p1", "02_agg"]
    tr = R.load_milestone_traces(sweep / "0")
    assert tr.name == "02_agg" and tr.actions.shape[::2] == (3, 1), "[episodes, steps, actions]"
    assert (tr.lengths == 200).all() and np.isnan(tr.actions[:, 200:]).all(), "NaN padded"
    assert tr.episode(0).shape == (200, 1) and np.isfinite(tr.episode(0)).all()
    assert R.load_milestone_traces(sweep / "0", "00_p0").name == "00_p0"
    lengths = R.episode_lengths(sweep)
    assert len(lengths) == 2 * 3 * 3 and set(lengths.columns) >= {"run", "milestone",
                                                                    "episode", "length", "seed"}


def test_terms_long_form(terms_run):
    t = R.load_terms(terms_run)
    assert sorted(t.term.unique()) == ["alive", "effort"] and len(t) == 20
    assert t.loc[(t.term == "alive") & (t.frames == 1000), "value"].item() == 200.0


# ---- clear errors ----------------------------------------------------------------------
def test_not_a_run_folder(tmp_path):
    with pytest.raises(R.RunFolderError, match=rf"{tmp_path}.*no config.yaml.*loco.train"):
        R.load_metrics(tmp_path)
    with pytest.raises(R.RunFolderError, match="not a folder"):
        R.find_runs(tmp_path / "nope")


def test_missing_files_are_named_with_their_producer(terms_run):
    with pytest.raises(R.RunFolderError, match=rf"{terms_run} has no eval.csv.*eval_every"):
        R.load_eval(terms_run)
    with pytest.raises(R.RunFolderError, match="has no evaluation.csv.*loco.evaluate"):
        R.load_evaluation(terms_run)
    with pytest.raises(R.RunFolderError, match="has no milestones.csv.*ddpg_coord"):
        R.load_milestones(terms_run)
    with pytest.raises(R.RunFolderError, match="has no milestones/<name>.npz.*ddpg_coord"):
        P.excitation_heatmap(terms_run)
    with pytest.raises(R.RunFolderError, match="milestones"):
        P.episode_length_boxplot(terms_run)
    (terms_run / "metrics.csv").unlink()
    with pytest.raises(R.RunFolderError, match=rf"{terms_run} has no metrics.csv"):
        P.learning_curves(terms_run)


def test_missing_milestone_and_gym_terms(sweep):
    with pytest.raises(R.RunFolderError, match="nope.npz.*has: 00_p0, 01_p1, 02_agg"):
        R.load_milestone_traces(sweep / "0", "nope")
    with pytest.raises(R.RunFolderError, match="no term_<name> columns.*not by env=gym"):
        R.load_terms(sweep)
    with pytest.raises(ValueError, match="no term_<name> columns"):
        P.reward_term_curves(sweep)


# ---- figures ---------------------------------------------------------------------------
def test_seed_band_of_known_curves():
    df = pd.DataFrame({"run": ["a"] * 3 + ["b"] * 3, "frames": [0, 10, 20] * 2,
                       "y": [0.0, 1.0, 2.0, 2.0, 3.0, 4.0]})
    band = P.seed_band(df, "frames", "y", points=3)
    assert band.frames.tolist() == [0, 10, 20] and band["mean"].tolist() == [1.0, 2.0, 3.0]
    assert band["std"].tolist() == [1.0, 1.0, 1.0] and (band.n == 2).all()
    spiky = pd.DataFrame({"run": "a", "frames": range(5), "y": [0.0, 0.0, -1e6, 0.0, 0.0]})
    assert P.seed_band(spiky, "frames", "y", points=5, smooth=3)["mean"].max() == 0.0


@needs_mpl
def test_figures_from_the_tiny_sweep(sweep, tmp_path):
    from matplotlib.figure import Figure

    figs = {
        "curves": P.learning_curves(sweep, save=tmp_path / "curves.png"),
        "curves_by": P.learning_curves(R.load_metrics(sweep), by="algo.name", band="minmax",
                                       save=tmp_path / "curves_by.png"),
        "eval": P.learning_curves(R.load_eval(sweep), y="eval_return",
                                  save=tmp_path / "eval.png"),
        "heat": P.excitation_heatmap(sweep / "0", episode=1, save=tmp_path / "heat.png"),
        "box": P.episode_length_boxplot(sweep, save=tmp_path / "box.png"),
    }
    for name, fig in figs.items():
        assert isinstance(fig, Figure) and is_png(tmp_path / f"{name}.png"), name
    assert len(figs["curves"].axes) == 2, "vs frames and vs wall time"
    assert figs["curves"].axes[1].get_xlabel() == "wall time (s)"
    assert len(figs["curves"].axes[0].collections) == 1, "a seed band for 2 runs"


@needs_mpl
def test_term_curves_and_left_right_heatmap_from_known_data(terms_run, tmp_path):
    fig = P.reward_term_curves(terms_run, save=tmp_path / "terms.png")
    assert is_png(tmp_path / "terms.png")
    assert [ax.get_title() for ax in fig.axes if ax.get_visible()] == ["alive", "effort"]
    rng = np.random.default_rng(0)
    actions = np.full((2, 50, 4), np.nan)
    actions[0, :40] = rng.uniform(size=(40, 4))
    actions[1, :50] = rng.uniform(size=(50, 4))
    tr = R.MilestoneTraces("known", np.array([40.0, 50.0]), actions)
    fig = P.excitation_heatmap(tr, names=["glut_r", "soleus_r", "glut_l", "soleus_l"],
                               save=tmp_path / "lr.png")
    titles = [ax.get_title() for ax in fig.axes]
    assert "known, episode 0: right leg" in titles and "known, episode 0: left leg" in titles
    assert fig.axes[-2].get_xlim() == (0.0, 0.4), "episode 0 is 40 steps of 10 ms"
    with pytest.raises(ValueError, match="3 names for 4 actions"):
        P.excitation_heatmap(tr, names=["a", "b", "c"])
    with pytest.raises(IndexError, match="has 2 episodes"):
        P.excitation_heatmap(tr, episode=2)
    lengths = pd.DataFrame({"milestone": ["m0"] * 5 + ["m1"] * 5,
                            "length": [10, 12, 11, 13, 9, 30, 31, 29, 35, 25]})
    fig = P.episode_length_boxplot(lengths, dt=None, save=tmp_path / "box.png")
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["m0", "m1"]
    assert is_png(tmp_path / "box.png")


# ---- notebooks -------------------------------------------------------------------------
@needs_mpl
@pytest.mark.parametrize("name", [
    "01_learning_curves",
    # its defaults run in the default suite (tests/test_notebooks.py)
    pytest.param("02_muscle_activation", marks=pytest.mark.slow)])
def test_notebook_runs_headless(sweep, tmp_path, name):
    pm = pytest.importorskip("papermill", reason="notebooks are executed with papermill "
                             "(pip install papermill ipykernel)")
    pytest.importorskip("ipykernel", reason="papermill needs the ipykernel kernel")
    out = tmp_path / f"{name}.ipynb"
    pm.execute_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"), str(out),
                        parameters={"run_dir": str(sweep), "out_dir": str(tmp_path / "fig")},
                        kernel_name="python3", cwd=str(ROOT), progress_bar=False)
    assert '"image/png"' in out.read_text(), "the notebook shows its figures"
    assert any(is_png(p) for p in (tmp_path / "fig").glob("*.png"))


IMITATE = ["+algo=sac_vec", "env=walk", "progress=false", "eval_every=0",
           "frames_per_batch=100", "collector.init_random_frames=100", "buffer.batch_size=16",
           "algo.actor.hidden=32", "algo.critic.hidden=32", "env.num_worlds=2",
           "total_frames=100", "env.observe_phase=true", "env.reference_init=1.0",
           "+env.reward.terms.imitation_pos=1.0"]


def test_imitation_terminations_record_the_phase_and_error_an_episode_ended_at(tmp_path):
    """Each world's end phase is its start phase plus its steps on the reference clock; a
    world that did not fall ended beyond max_error (RMS); without early termination the
    analysis refuses the run."""
    from loco.analysis.terminations import imitation_terminations, summary_lines

    run = tmp_path / "run"
    train_in_process(make_cfg(*IMITATE, "env.imitation.max_error=0.1"), run)
    t = imitation_terminations(run, worlds=6, max_steps=40)
    period = 110 * t.control_dt  # the reference cycle: 110 control steps
    want = (t.start_phase + t.steps * t.control_dt / period) % 1.0
    np.testing.assert_allclose(t.end_phase, want, atol=1e-9)
    deviated = t.ended & ~t.fell
    assert deviated.any()
    rms = np.sqrt((t.error[deviated] ** 2).mean(1))
    assert (rms > 0.1).all()
    assert t.excitation_before.shape == (6, 22) and len(t.joint_names) == 6
    text = "\n".join(summary_lines(t))
    assert "mid-gait starts" in text and "knee_angle_r" in text and "vasti_r" in text
    plain = tmp_path / "plain"
    train_in_process(make_cfg(*IMITATE), plain)
    with pytest.raises(ValueError, match="max_error"):
        imitation_terminations(plain, worlds=2, max_steps=5)


def test_fall_anatomy_names_the_first_angle_and_counts_single_point_contacts():
    """A hand-made episode: the yaw ramps past 20 deg at 0.3 s, the roll jumps at 0.6 s; contacts
    alternate one and three geoms, and the body turns only on the one-geom steps."""
    import mujoco

    from loco.analysis.falls import contact_counts, episode_anatomy

    dt, n = 0.01, 100
    t = np.arange(n) * dt
    rpy = np.radians(np.stack([np.where(t > 0.6, 25.0, 0.0), np.full(n, 10.0),
                               np.clip(t, 0, 0.5) / 0.3 * 20.5], 1))
    contacts = np.where(np.arange(n) < 50, 1, 3)
    contacts[-5:] = 0
    row = episode_anatomy(rpy, contacts, dt, 20.0)
    assert row["first"] == "yaw" and row["yaw_s"] == pytest.approx(0.30)
    assert row["roll_s"] == pytest.approx(0.61, abs=0.011) and np.isnan(row["pitch_s"])
    assert row["single_share"] == pytest.approx(50 / 95)
    assert row["yaw_rate_single"] > 50 and row["yaw_rate_multi"] < 5
    assert row["seconds"] == pytest.approx(1.0)
    model = mujoco.MjModel.from_xml_path(str(ROOT / "assets" / "models" / "gait14dof22musc.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    ty = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "pelvis_ty")]
    up, lifted = data.qpos.copy(), data.qpos.copy()
    up[ty] -= 0.01  # the keyframe's feet hover 2 mm above the floor: press them onto it
    lifted[ty] += 0.5
    counts = contact_counts(model, np.stack([up, lifted]), np.zeros((2, model.nv)))
    assert counts[0] >= 2 and counts[1] == 0
