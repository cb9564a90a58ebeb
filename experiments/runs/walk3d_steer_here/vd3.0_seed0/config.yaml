env:
  name: walk
  factory: loco.envs.mujoco_batch:make_loco_env
  task: walk
  body: gait14dof22musc_et
  terrain: flat
  mjcf: null
  foot_contact:
    condim: 4
    friction:
    - 0.8
    - 0.02
    - 0.0001
  max_qvel: 200.0
  obs_exclude:
  - v_tgt
  obs_norm: false
  obs_norm_steps: 200
  num_worlds: 10
  physics_threads: 1
  control_dt: 0.01
  max_episode_steps: 500
  fall_height: 0.6
  init_noise: 0.0
  reward:
    terms:
      stand_alive: 1.0
      imitation_pos: 0.6
      imitation_vel: 0.6
      upright_progress: 0.0
      imitation_speed: 2.0
      velocity_deviation: 3.0
    normalise: []
  assist:
    scale: 0.0
    stiffness:
      pelvis_tz: 5000.0
      pelvis_list: 2000.0
      pelvis_rotation: 2000.0
      hip_adduction_r: 500.0
      hip_adduction_l: 500.0
    damping:
      pelvis_tz: 500.0
      pelvis_list: 200.0
      pelvis_rotation: 200.0
      hip_adduction_r: 20.0
      hip_adduction_l: 20.0
    adapt: null
  reference_init: 1.0
  reference_init_speed: 1.2
  reference_init_plant: true
  reference_init_vel_scale:
  - 0.0
  - 1.0
  reference_init_blend:
  - 0.0
  - 1.0
  reference_init_vel_blend: false
  reference_init_phase:
  - 0.0
  - 0.1
  reference_init_pelvis: true
  reference_init_blend_adapt:
    paces: velocity
    start: 0.0
    target_m: 2.0
    rate: 0.5
    raise_below: 0.2
    step: 0.05
    window: 20
    focus: 0.5
    judge_at:
    - 0.0
    - 0.25
  gait_reference: null
  gait_reference_array: null
  observe_phase: true
  imitation:
    joints:
    - hip_flexion_r
    - hip_adduction_r
    - knee_angle_r
    - ankle_angle_r
    - hip_flexion_l
    - hip_adduction_l
    - knee_angle_l
    - ankle_angle_l
    alpha_pos: 10.0
    alpha_vel: 1.0
    phase0: 0.0
    max_error: null
    error_window: 0.0
    onset_s: 0.0
    speed: 1.242
    speed_tau: 0.5
    alpha_speed: 4.0
  difficulty: 2
  sink_r:
  - 5.0
  - 5.0
  target_reach_m: 1.0
  target_heading_adapt:
    start: 0.0
    target: 0.9
    rate: 0.5
    step: 0.1
    window: 10
    min_speed: 0.3
  field_spacing: 0.5
  parts:
    pelvis: pelvis
    head: head
    foot_l: toes_l
    foot_r: toes_r
  imu_reference: null
  imu_reference_array: null
  observe_target: true
  step_upright: 0.9
buffer:
  name: segment_per
  builder: loco.buffers.segment_per:make_segment_buffer
  capacity: 250000
  batch_size: 26
  segment_length: 10
  overlap: 5
  alpha_init: 0.1
  alpha_final: 0.9
  beta_init: 0.1
  beta_final: 0.9
  anneal_updates: 3000
collector:
  name: sync
  num_workers: 1
  init_random_frames: 0
logger:
  backends:
  - csv
seed: 0
device: auto
num_threads: 1
total_frames: 250000
frames_per_batch: 500
eval_every: 10000
eval_episodes: 5
eval_env:
  reference_init: 0.0
  imitation:
    max_error: null
  reference_init_blend: 0.0
  reference_init_vel_blend: true
  max_episode_steps: 1000
  assist:
    scale: 0.0
  init_noise: 0.02
checkpoint_every: 10000
resume: null
stages: []
checkpoint:
  buffer: stop
  snapshots: true
progress: false
algo:
  name: sac_vec
  recipe: loco.algos.sac_vec
  gamma: 0.99
  tau: 0.005
  lr_actor: 0.0003
  lr_critic: 0.0003
  lr_alpha: 0.0
  alpha_init: 0.01
  target_entropy: box
  utd_ratio: 0.25
  n_steps: 5
  value_rescale_eps: 0.001
  entropy_head: true
  vector_reward: true
  priority_eta: 0.9
  loss_function: l2
  critic_warmup_frames: 20000
  init_excitation:
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  - 0.05
  init_std: null
  pretrained: agent:walk3d_from_rest
  anchor_weight: 10
  actor:
    hidden: 256
    depth: 4
    activation: elu
    layer_norm: true
    residual: true
    max_std: null
  critic:
    hidden: 256
    depth: 4
    activation: relu
    layer_norm: true
    residual: true
