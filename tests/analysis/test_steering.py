"""Steering figures on pelvis paths with known answers (loco.analysis.steering)."""

import numpy as np
import pytest

from loco.analysis.rollout import Rollout
from loco.analysis.steering import cross_track, episode_steering, heading_error

DT = 0.01


def line(a, b, steps):
    return np.linspace(a, b, steps, endpoint=False)


def test_straight_to_the_target_has_no_error():
    xy = line([0.0, 0.0], [3.0, 0.0], 300)  # 1 m/s straight at the target
    tgt = np.tile([5.0, 0.0], (300, 1))
    assert np.allclose(cross_track(xy, tgt), 0.0)
    assert np.allclose(heading_error(xy, tgt, DT), 0.0)


def test_walking_away_is_180_degrees_and_sideways_is_the_offset():
    tgt = np.tile([5.0, 0.0], (300, 1))
    away = line([0.0, 0.0], [-3.0, 0.0], 300)
    assert np.allclose(heading_error(away, tgt, DT), 180.0)
    side = np.stack([np.zeros(300), np.linspace(0.0, 1.5, 300)], 1)  # drifting left
    assert np.allclose(cross_track(side, tgt), side[:, 1])
    slow = line([0.0, 0.0], [0.5, 0.0], 300)  # 0.17 m/s: standing still, not heading
    assert len(heading_error(slow, tgt, DT)) == 0


def test_a_new_target_starts_its_line_at_the_old_one():
    leg1, leg2 = line([0.0, 0.0], [5.0, 0.0], 500), line([5.0, 0.0], [5.0, 5.0], 500)
    xy = np.concatenate([leg1, leg2])
    tgt = np.concatenate([np.tile([5.0, 0.0], (500, 1)), np.tile([5.0, 5.0], (500, 1))])
    assert np.allclose(cross_track(xy, tgt), 0.0)  # from the start, then from (5, 0)
    r = Rollout("turn", DT, np.array([1000.0]),
                {"ground_xy": xy[None], "target_xy": tgt[None],
                 "targets": np.r_[np.zeros(500), np.ones(500)][None]})
    row = episode_steering(r, 0, max_steps=1000)
    assert row["targets"] == 1 and row["lasted"] and row["seconds"] == pytest.approx(10.0)
    assert row["path_m"] == pytest.approx(10.0, abs=0.02)
    assert row["cross_track_rms_m"] == pytest.approx(0.0, abs=1e-9)
    # heading error only in the windows that straddle the corner (<= 45 deg of 50 of 950)
    assert 0.0 < row["heading_err_deg"] < 45.0 * 50 / 950


def test_a_rollout_without_targets_is_refused():
    r = Rollout("flat", DT, np.array([3.0]), {"ground_xy": np.zeros((1, 3, 2)),
                                               "target_xy": np.full((1, 3, 2), np.nan)})
    with pytest.raises(ValueError, match="env.difficulty >= 1"):
        episode_steering(r, 0)
