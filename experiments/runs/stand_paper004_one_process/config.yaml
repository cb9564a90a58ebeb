env:
  name: stand
  factory: loco.envs.mujoco_batch:make_loco_env
  task: stand
  body: gait14dof22musc
  terrain: flat
  mjcf: null
  foot_contact: null
  max_qvel: 200.0
  obs_exclude: []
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
      stand_grf: 1.0
      stand_effort: 1.0
      stand_height: 8.0
      stand_pelvis_vel: 8.0
      stand_pelvis_angvel: 8.0
      stand_joint_angles: 64.0
      stand_joint_change: 64.0
      stand_pitch: 8.0
      stand_roll: 8.0
      stand_adduction: 512.0
    normalise:
    - stand_effort
    - stand_height
    - stand_pelvis_vel
    - stand_pelvis_angvel
    - stand_joint_angles
    - stand_joint_change
    - stand_pitch
    - stand_roll
    - stand_adduction
  assist: null
buffer:
  name: plain
  builder: loco.buffers.plain:make_plain_buffer
  capacity: 1000000
  batch_size: 256
  n_steps: 5
  gamma: 0.99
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
total_frames: 1340000
frames_per_batch: 500
eval_every: 20000
eval_episodes: 5
eval_env: {}
checkpoint_every: 20000
resume: /tmp/s56/stand_seed0
stages: []
checkpoint:
  buffer: stop
  snapshots: false
progress: false
algo:
  name: ddpg_coord
  recipe: loco.algos.ddpg_coord
  gamma: 0.99
  tau: 0.005
  lr_actor: 0.0001
  lr_critic: 0.001
  utd_ratio: 0.25
  loss_function: l2
  twin_critics: true
  policy_noise: 0.1
  noise_clip: 0.2
  actor_delay: 2
  bc_alpha: null
  n_policies: 2
  latent: 16
  observer_hidden:
  - 32
  policy_hidden:
  - 128
  - 128
  coord_hidden:
  - 64
  activation: relu
  critic_hidden:
  - 256
  - 256
  critic_layer_norm: true
  milestone_episodes: 35
  critic_warmup_frames: 0
  init_excitation: null
  exploration:
    kind: ou
    sigma_init: 0.2
    sigma_end: 0.05
    annealing_frames: 200000
    ou_theta: 0.15
  stages:
  - name: policy0
    kind: train_policy
    policy: 0
    frames: 20000
    random_frames: 1000
  - name: policy1
    kind: train_policy
    policy: 1
    frames: 20000
    random_frames: 1000
  - name: aggregate
    kind: aggregate
    frames: 300000
  - name: expand
    kind: expand
    copy_from: 0
    frames: 300000
  - name: refine
    kind: refine
    frames: 200000
    freeze_observers: true
  - name: refine2
    kind: refine
    frames: 200000
    freeze_observers: true
  - name: refine3
    kind: refine
    frames: 300000
    freeze_observers: true
    gamma: 0.995
    critic_warmup_frames: 20000
