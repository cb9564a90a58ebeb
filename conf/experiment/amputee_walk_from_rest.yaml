# @package _global_
# The transfemoral amputee (15 muscles with the elastic-tendon fit, powered prosthetic knee
# and ankle) trained with the 3D walker's recipe of walk3d_from_rest: sac_vec imitating the
# measured gait cycle on both sides (the prosthetic knee and ankle track the cycle's left
# knee and ankle through their motors), mid-gait starts, a gait clock, no target field, the
# lateral assist lowered to 0, then start curricula toward standing at rest. Not paper 002's
# task or algorithm (PPO, standing starts, no assist; amputee_rsi is that run).
# python -m loco.train +experiment=amputee_walk_from_rest   (3.5M frames; resumes)
# No planar twin exists for the amputee, so its first stages run on the 3D body under the
# full lateral assist (which holds it nearly planar) where the walker's ran on the planar
# body; from assist_steps on the stages are the walker's:
#   imitate_midgait  mid-gait starts (90 %), episodes that leave the cycle (0.4 rad) end
#   consolidate      the same without early termination, at a tenth of the actor's rate
#   from_standing    starts blended between the standing pose and the cycle's
#   assist_*         the self-paced lateral assist lowered from 1 to 0
#   push_pose        unassisted; starts at the gait's speed, their pose paced toward standing
#   push_speed       the start speed paced toward rest over every pose
#   from_rest        the start speed paced toward rest, judged at near-standing poses
# Terrain: env.terrain=uneven (0.6 cm peaks) for the uneven-ground run.
defaults:
  - /algo: sac_vec
  - /env/assist: lateral
  - /env/imitation: with_adduction
  - override /env: walk
  - override /env/reward: gait_imitation
  - _self_

seed: 0
total_frames: 3490000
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
  # 15 muscles near a low excitation, the two prosthesis motors at zero torque
  init_excitation: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05,
                    0.05, 0.05, 0.05, 0.05, 0.0, 0.0]
env:
  body: transfemoral_amputee_et
  parts: {foot_l: pros_foot_l}   # the prosthetic foot is the left foot
  num_worlds: 10
  max_episode_steps: 500
  obs_exclude: [v_tgt]
  observe_phase: true
  reference_init: 0.9
  imitation:
    max_error: 0.4
    alpha_vel: 1.0
  reward:
    terms:
      upright_progress: 0.0   # a head at weight 0, carried through the stages
eval_env:   # mid-gait starts under the assist until assist_steps
  reference_init: 1.0
  max_episode_steps: 1000
  imitation:
    max_error: null
stages:
  - name: imitate_midgait
    frames: 400000
  - name: consolidate
    frames: 100000
    start: modules
    replay: empty
    set:
      algo: {lr_actor: 3.0e-5}
      collector: {init_random_frames: 0}
      env: {imitation: {max_error: null}}
  - name: from_standing
    frames: 300000
    start: modules
    replay: empty
    milestone_episodes: 10
    set:
      env: {reference_init: 1.0, reference_init_blend: [0.0, 1.0]}
      eval_env: {reference_init_blend: 0.0}
  - name: assist_steps
    frames: 150000
    start: modules
    replay: empty
    set:
      algo: {lr_actor: 3.0e-4}
      env:
        assist: {scale: 1.0, adapt: {target_steps: 350, step: 0.05, window: 20,
                                     raise_below: 200}}
      eval_env: {assist: {scale: 0.0}}
  - name: assist_distance
    frames: 170000
    start: modules
    replay: empty
    set:
      env:
        assist:
          scale: 0.45
          adapt: {target_steps: null, target_m: 3.5, raise_below: 2.0}
  - name: assist_speed
    frames: 200000
    start: modules
    replay: empty
    set:
      env:
        assist: {scale: 0.3, adapt: {target_m: 1.5, step: 0.025, raise_below: 0.8}}
        reward: {terms: {imitation_speed: 2.0}}
  - name: assist_pelvis
    frames: 150000
    start: modules
    replay: empty
    set:
      env:
        assist: {scale: 0.15}
        reference_init_pelvis: true
  - name: assist_slow
    frames: 250000
    start: modules
    replay: empty
    set:
      env:
        assist: {scale: 0.1, adapt: {target_m: 3.0, step: 0.0125}}
  - name: assist_off
    frames: 500000
    start: modules
    replay: empty
    set:
      env:
        assist: {scale: 0.05}
  - name: push_pose
    frames: 260000
    start: modules
    replay: empty
    set:
      algo: {lr_alpha: 0.0}
      env:
        assist: {scale: 0.0, adapt: null}
        foot_contact: {condim: 4, friction: [0.8, 0.02, 0.0001]}
        reference_init_vel_blend: false
        reference_init_phase: [0.0, 0.1]
        reference_init_blend_adapt: {start: 0.75, target_m: 2.0, rate: 0.5, raise_below: 0.2,
                                     step: 0.05, window: 20, focus: 0.5}
      eval_env: {reference_init_vel_blend: true}
  - name: push_speed
    frames: 194000
    start: modules
    replay: empty
    set:
      env:
        reference_init_vel_scale: [0.0, 1.0]
        reference_init_blend_adapt: {paces: velocity, start: 1.0}
  - name: from_rest
    frames: 816000
    start: modules
    replay: empty
    milestone_episodes: 10
    set:
      env:
        reference_init_blend_adapt: {start: 0.5, judge_at: [0.0, 0.25]}
