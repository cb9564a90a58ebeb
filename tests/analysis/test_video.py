"""Rollout videos (loco.analysis.video): offscreen frames with muscles coloured by
excitation, MP4/GIF writing, `python -m loco.evaluate video=true`. Rendering tests are
skipped only when no offscreen OpenGL backend (EGL, OSMesa) works on this machine."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from conftest import loco_cli, make_cfg, train_in_process

from loco.analysis import video as V


def _backend_or_skip() -> str:
    try:
        return V.gl_backend()
    except V.RenderError as e:
        pytest.skip(f"no offscreen OpenGL backend on this machine: {e}")


@pytest.fixture(scope="module")
def body_model():
    from loco.envs.tasks import load_task_body

    return load_task_body({"body": "gait14dof22musc", "terrain": "flat"}).model


def test_frames_show_muscles_coloured_by_excitation(body_model):
    _backend_or_skip()
    m = body_model
    key = m.key_qpos[0]
    qpos = np.stack([key, key])
    excitation = np.stack([np.zeros(m.nu), np.ones(m.nu)])
    frames = list(V.render_frames(m, qpos, excitation, width=160, height=120, distance=2.5))
    assert len(frames) == 2 and frames[0].shape == (120, 160, 3) and frames[0].dtype == np.uint8
    assert frames[0].std() > 5, "something was drawn"
    a, b = frames[0].astype(int), frames[1].astype(int)
    changed = np.abs(a - b).sum(-1) > 30
    assert changed.sum() > 20, "the tendons' colour follows the excitation"
    # where the muscles changed, excitation 1 is redder and less blue than excitation 0
    assert (b[changed, 0] - b[changed, 2]).mean() > (a[changed, 0] - a[changed, 2]).mean() + 50
    _, tendons = V.muscle_tendons(m)
    assert len(tendons) == 22
    np.testing.assert_allclose(m.tendon_rgba[tendons], np.tile(V.HIGH_RGBA, (22, 1)), atol=1e-6)


def test_excitation_colours_and_writers(tmp_path, monkeypatch):
    rgba = V.excitation_rgba(np.array([0.0, 1.0, 2.0, np.nan]))
    np.testing.assert_allclose(rgba[[0, 3]], [V.LOW_RGBA] * 2)
    np.testing.assert_allclose(rgba[[1, 2]], [V.HIGH_RGBA] * 2)
    frames = [np.full((32, 48, 3), v, np.uint8) for v in (0, 120, 240)]
    gif = V.write_video(frames, tmp_path / "a.gif", fps=10)
    assert gif.read_bytes()[:6] == b"GIF89a"
    if importlib.util.find_spec("imageio_ffmpeg") is not None:
        mp4 = V.write_video(frames, tmp_path / "a.mp4", fps=10)
        assert mp4.suffix == ".mp4" and mp4.read_bytes()[4:8] == b"ftyp"
    real = importlib.util.find_spec
    monkeypatch.setattr(V.importlib.util, "find_spec",
                        lambda name, *a: None if name == "imageio_ffmpeg" else real(name, *a))
    with pytest.warns(UserWarning, match="imageio-ffmpeg is not installed: writing a GIF"):
        out = V.write_video(frames, tmp_path / "b.mp4")
    assert out.name == "b.gif" and out.read_bytes()[:6] == b"GIF89a"


def test_no_backend_error_says_what_to_install(monkeypatch):
    def broken(name):
        raise ImportError(f"lib{name} missing")

    monkeypatch.setattr(V, "_BACKEND", None)
    monkeypatch.setattr(V, "_context_class", broken)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with pytest.raises(V.RenderError, match=r"egl: ImportError: libegl missing; osmesa: .*"
                       r"libegl1.*MUJOCO_GL=egl.*libosmesa6.*MUJOCO_GL=osmesa"):
        V.gl_backend()


@pytest.mark.slow  # renders frames (~13 s); test_agents renders an agent's video
def test_evaluate_writes_a_video_of_a_checkpoint(tmp_path):
    _backend_or_skip()
    run = tmp_path / "run"
    train_in_process(make_cfg(
        "+algo=sac_vec", "env=walk", "progress=false", "frames_per_batch=100",
        "collector.init_random_frames=100", "buffer.batch_size=16", "algo.utd_ratio=0.02",
        "algo.actor.hidden=32", "algo.critic.hidden=32", "eval_every=0",
        "env.max_episode_steps=50", "total_frames=100"), run)
    out = loco_cli("loco.evaluate", f"run={run}", "episodes=1", "video=true",
                   "video_steps=12", timeout=240)
    assert out.returncode == 0, out.stderr[-2000:]
    video = run / "video.mp4" if importlib.util.find_spec("imageio_ffmpeg") else run / "video.gif"
    assert f"video={video}" in out.stdout and video.stat().st_size > 1000
    assert (run / "rollouts" / "video.npz").is_file() and (run / "evaluation.csv").is_file()
    from loco.evaluate import main

    with pytest.raises(SystemExit, match=r"unknown arguments: \['vidoe_steps'\]"):
        main([f"run={run}", "video=true", "vidoe_steps=3"])
