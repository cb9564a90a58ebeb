# @package _global_
# Steering to L2M2019 targets (paper 000 section 2.1: difficulty 2, targets at +-90 deg):
# the registered walker (agent walk3d_from_rest, which never saw the target field) loaded
# into a run that observes it (the 339-value L2M2019 state and its gait clock; the field's
# input columns start at zero weight, so at frame 0 it acts as the agent) and trained on in
# its last stage's setting with the field's direction paid: its progress and speed terms
# already point at the target, and Eq. 13's velocity_deviation (a new critic head) pays
# following the field.
# python -m loco.train +experiment=walk3d_steer   (300k frames; ~1.3 h alone on one core)
# Departs from the paper: a target counts as reached once the pelvis passes within 1 m of it
# (env.target_reach_m; L2M2019 asks the agent to stay within 0.3 m for 2-4 s), then the next
# is drawn 5 m further at a new heading; the walker imitates the measured gait and has a
# clock; sinks 5 m apart (paper 000), not osim-rl's 5-7 m. Measured: eval_targets (targets
# reached per 10 s evaluation episode, from the standing keyframe at rest).
defaults:
  - walk3d_finetune
  - _self_

total_frames: 300000
env:
  obs_exclude: []           # the target field observed
  difficulty: 2
  target_reach_m: 1.0
  reward:
    terms:
      velocity_deviation: 1.0
