# @package _global_
# The 3D walker that walks from the standing keyframe at rest past the 5 m target (sac_vec
# imitating the measured gait cycle on the 22-muscle body with the elastic-tendon fit and
# torsional foot friction; not paper 000's task: no target field, a gait clock, imitation
# rewards, a lateral assist lowered to 0 and start curricula on the way; the last stage and
# the result are unassisted).
# python -m loco.train +experiment=walk3d_from_rest   (3.64M frames; ~16 h on 2 cores; resumes)
# The planar stages of walk_planar_from_standing, then on the 3D body:
#   assist_*     the self-paced lateral assist (springs on the pelvis and hip adduction)
#                lowered from 1 to 0 over six stages
#   push_pose    unassisted; starts at the gait's speed, their pose paced toward standing
#   push_speed   the start speed paced toward rest over every pose
#   from_rest    the start speed paced toward rest, judged at near-standing poses
# Committed figure: from the standing keyframe at rest the walker passes the target 5 m
# ahead in 4.48 s; with 0.02 rad joint noise 20 of 20 episodes.
defaults:
  - walk_planar_from_standing
  - _self_

total_frames: 3642000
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
  - name: assist_steps
    frames: 150000
    start: modules
    replay: empty
    set:
      algo: {lr_actor: 3.0e-4}
      env:
        name: walk
        body: gait14dof22musc_et
        max_episode_steps: 500
        imitation:
          joints: [hip_flexion_r, hip_adduction_r, knee_angle_r, ankle_angle_r,
                   hip_flexion_l, hip_adduction_l, knee_angle_l, ankle_angle_l]
        assist:   # conf/env/assist/lateral.yaml, lowered by episode length
          scale: 1.0
          stiffness: {pelvis_tz: 5000.0, pelvis_list: 2000.0, pelvis_rotation: 2000.0,
                      hip_adduction_r: 500.0, hip_adduction_l: 500.0}
          damping: {pelvis_tz: 500.0, pelvis_list: 200.0, pelvis_rotation: 200.0,
                    hip_adduction_r: 20.0, hip_adduction_l: 20.0}
          adapt: {target_steps: 350, step: 0.05, window: 20, raise_below: 200}
      eval_env: {max_episode_steps: 1000, assist: {scale: 0.0}}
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
    frames: 1028000
    start: modules
    replay: empty
    milestone_episodes: 10
    set:
      env:
        reference_init_blend_adapt: {start: 0.5, judge_at: [0.0, 0.25]}
