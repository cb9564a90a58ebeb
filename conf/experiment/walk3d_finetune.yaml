# @package _global_
# The registered 3D walker (agent walk3d_from_rest) trained on in its last stage's setting
# (from_rest of walk3d_from_rest: unassisted, start speed paced toward rest, judged at
# near-standing poses) for a fixed budget: the control arm of the IMU ablation (paper 000
# section 2.1, Fig. 8); `+experiment=walk3d_imu` adds the Eq. 10 IMU terms at this budget.
# python -m loco.train -m +experiment=walk3d_finetune,walk3d_imu seed=0,1,2
#   (150k frames each; ~40 min alone on one core)
# The config is walk3d_from_rest's last stage (its stages' changes restated here; a test
# checks them against that stage) with the agent's modules and its evaluation setting.
defaults:
  - walk3d_from_rest
  - _self_

total_frames: 150000
stages: []
algo:
  pretrained: agent:walk3d_from_rest
  lr_alpha: 0.0
  critic_warmup_frames: 20000   # critic-only updates first: the IMU arm's new heads start
                                # untrained (the same in both arms)
collector:
  init_random_frames: 0
env:
  name: walk
  body: gait14dof22musc_et
  max_episode_steps: 500
  foot_contact: {condim: 4, friction: [0.8, 0.02, 0.0001]}
  imitation:
    max_error: null
    joints: [hip_flexion_r, hip_adduction_r, knee_angle_r, ankle_angle_r,
             hip_flexion_l, hip_adduction_l, knee_angle_l, ankle_angle_l]
  assist:
    scale: 0.0
    stiffness: {pelvis_tz: 5000.0, pelvis_list: 2000.0, pelvis_rotation: 2000.0,
                hip_adduction_r: 500.0, hip_adduction_l: 500.0}
    damping: {pelvis_tz: 500.0, pelvis_list: 200.0, pelvis_rotation: 200.0,
              hip_adduction_r: 20.0, hip_adduction_l: 20.0}
    adapt: null
  reference_init: 1.0
  reference_init_blend: [0.0, 1.0]
  reference_init_pelvis: true
  reference_init_phase: [0.0, 0.1]
  reference_init_vel_blend: false
  reference_init_vel_scale: [0.0, 1.0]
  reference_init_blend_adapt: {paces: velocity, start: 0.0, target_m: 2.0, rate: 0.5,
                               raise_below: 0.2, step: 0.05, window: 20, focus: 0.5,
                               judge_at: [0.0, 0.25]}
    # the start speed's pacer begins at rest, where the agent's ended (its card keeps no
    # curriculum state): begun at the stage's 0.5, training starts were at half the gait's
    # speed or more, and both arms forgot walking from rest within 10k frames of the first
    # actor updates (2 seeds each, experiments/README.md)
  reward:
    terms:
      imitation_speed: 2.0
eval_env:   # the agent's figure setting: the standing keyframe at rest, 0.02 rad joint noise
  reference_init: 0.0
  reference_init_blend: 0.0
  reference_init_vel_blend: true
  max_episode_steps: 1000
  assist: {scale: 0.0}
  init_noise: 0.02
