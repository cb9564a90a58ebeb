# Walk (paper 000 section 2.1; osim-rl L2M2019 semantics) on the 22-muscle 3D body.
name: walk
factory: loco.envs.mujoco_batch:make_loco_env
task: walk
body: gait14dof22musc       # assets/models/bodies/<body>.yaml (or a path to your own)
terrain: flat               # flat | uneven (a key of the body YAML's `mjcf:` map)
mjcf: null                  # override the scene file (bring your own body)
foot_contact: null          # e.g. {condim:4,friction:[0.8,0.02,0.0001]}: torsional friction on the feet (loco/envs/foot_contact.py)
max_qvel: 200.0            # |qvel| above this ends a world's episode as unstable (finite blow-ups)
obs_exclude: []            # observation groups left out of `observation` (e.g. [v_tgt])
obs_norm: false            # standardise observations by fixed task statistics (loco.envs.obs_norm;
                           #   +env.obs_norm_steps=N random-excitation steps, default 200)
num_worlds: 1               # worlds stepped per env (batch_size [N]); N frames per env step
control_dt: 0.01            # s per action (physics substeps = control_dt / model timestep)
max_episode_steps: 1000     # osim-rl: 1000 (difficulty 0-2), 2500 (difficulty 3)
fall_height: 0.6            # m, pelvis height that ends the episode
init_noise: 0.0             # uniform joint-angle noise at reset (rad)
difficulty: 1               # 0: constant 1.4 m/s; 1: sink straight ahead; 2: +-90 deg; 3: +-180 deg, 2 targets
sink_r: [5.0, 5.0]          # m, distance of each new target (osim-rl draws 5-7; paper 000: [5, 0])
field_spacing: 0.5          # m between the 11 x 11 observed field points (osim-rl code: 1.0)
parts: {pelvis: pelvis, head: head, foot_l: toes_l, foot_r: toes_r}   # Eq. 11 points
imu_reference: null         # path for loco.data.reference.load_imu_reference (null: its default)
imu_reference_array: null   # or an inline [T, 3] roll/pitch/yaw array (rad, 100 Hz)
reward:
  terms:
    alive: 0.1              # paper 000 Eq. 1-2 (osim-rl L2M2019 round 1 weights)
    footstep: 10.0
    velocity_cost: 1.0
    effort_cost: 1.0
  normalise: []
  # Eq. 11-15 and Eq. 10 terms, e.g. +env.reward.terms.crossing_legs=1.0
  # (crossing_legs, velocity_deviation, pelvis_velocity_bonus, dense_effort, target_bonus,
  #  imu_roll, imu_pitch, imu_yaw; use env=walk_imu for the paper's full vector);
  # step_advance (loco/rewards/stepping.py): metres per footstep, not paid for falling
  # (paid while the pelvis is above +env.step_upright=0.9 of its height at reset)
