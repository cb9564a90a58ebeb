# @package _global_
# The planar walker that walks from standing (paper 000's sac_vec on the planar twin of the
# 22-muscle body with the elastic-tendon fit, imitating the measured gait cycle; not paper
# 000's task: no target field, a gait clock, imitation rewards, mid-gait starts).
# python -m loco.train +experiment=walk_planar_from_standing   (740k frames; ~3.5 h on 2 cores)
# Three stages, each from the last one's modules with fresh optimisers and replay:
#   imitate_midgait  mid-gait starts (90 %), ending episodes that leave the cycle (0.4 rad)
#   consolidate      the same without early termination, at a tenth of the actor's rate
#   from_standing    starts blended between the standing pose and the cycle's
# Committed figure: from the standing keyframe at rest, clock at a random phase, 9 of 10
# episodes walk the full 10 s (9.4-12.2 m) at the end of from_standing.
defaults:
  - /algo: sac_vec
  - override /env: walk_planar
  - override /env/reward: gait_imitation
  - _self_

seed: 0
total_frames: 740000
frames_per_batch: 500
eval_every: 10000
checkpoint_every: 10000
eval_episodes: 5
checkpoint:
  snapshots: true
buffer:
  batch_size: 26            # segments of 10 steps per update (260 transitions)
algo:
  lr_actor: 3.0e-4
  lr_critic: 3.0e-4
  lr_alpha: 3.0e-3
  alpha_init: 0.01
  target_entropy: box
  utd_ratio: 0.25
  # the actor starts near a low excitation (open-loop prior, not in paper 000)
  init_excitation: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05,
                    0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
env:
  body: gait14dof22musc_planar_et   # the planar twin with the elastic-tendon fit
  num_worlds: 10
  obs_exclude: [v_tgt]
  observe_phase: true
  reference_init: 0.9
  imitation:
    max_error: 0.4
    alpha_vel: 1.0
  reward:
    terms:
      upright_progress: 0.0   # a head at weight 0 (kept: its critic output carries on)
eval_env:
  reference_init: 0.0
  imitation:
    max_error: null
stages:
  - name: imitate_midgait
    frames: 340000
  - name: consolidate
    frames: 100000
    start: modules
    replay: empty
    set:
      algo: {lr_actor: 3.0e-5}
      collector: {init_random_frames: 0}
      env: {imitation: {max_error: null}}
      eval_env: {reference_init: 1.0}
  - name: from_standing
    frames: 300000
    start: modules
    replay: empty
    milestone_episodes: 10
    set:
      env: {reference_init: 1.0, reference_init_blend: [0.0, 1.0]}
      eval_env: {reference_init_blend: 0.0}
