# Stand (paper 004 section 2.1) on the 22-muscle 3D body: loco.envs.mujoco_batch.
name: stand
factory: loco.envs.mujoco_batch:make_loco_env
task: stand
body: gait14dof22musc       # assets/models/bodies/<body>.yaml (or a path to your own)
terrain: flat               # a key of the body YAML's `mjcf:` map (flat | uneven)
mjcf: null                  # override the scene file (bring your own body)
foot_contact: null          # e.g. {condim:4,friction:[0.8,0.02,0.0001]}: torsional friction on the feet (loco/envs/foot_contact.py)
max_qvel: 200.0            # |qvel| above this ends a world's episode as unstable (finite blow-ups)
obs_exclude: []            # observation groups left out of `observation` (e.g. [v_tgt])
obs_norm: false            # standardise observations by fixed task statistics (loco.envs.obs_norm;
                           #   +env.obs_norm_steps=N random-excitation steps, default 200)
num_worlds: 1               # worlds stepped per env (batch_size [N]); N frames per env step
control_dt: 0.01            # s per action (physics substeps = control_dt / model timestep)
max_episode_steps: 500      # 5 s
fall_height: 0.6            # m, pelvis height that ends the episode
init_noise: 0.0             # uniform joint-angle noise at reset (rad)
reward:
  # Norm. Score = R_alive + R_GRF - Cost / sum(cost weights)   (paper 004 Eq. 1-8)
  terms:
    stand_alive: 1.0          # Eq. 2
    stand_grf: 1.0            # Eq. 1
    stand_effort: 1.0         # Eq. 3  ||m^a||
    stand_height: 8.0         # Eq. 4  (H - H^s)^-
    stand_pelvis_vel: 8.0     # Eq. 5  ||p_dot||
    stand_pelvis_angvel: 8.0  # Eq. 5  ||theta_dot^p|| / pi
    stand_joint_angles: 64.0  # Eq. 5  ||theta^J|| / pi
    stand_joint_change: 64.0  # Eq. 5  ||delta theta^J|| / pi
    stand_pitch: 8.0          # Eq. 6  (gamma / pi)^2
    stand_roll: 8.0           # Eq. 6  (phi / pi)^2
    stand_adduction: 512.0    # Eq. 7  ||theta_add|| / pi
  normalise: [stand_effort, stand_height, stand_pelvis_vel, stand_pelvis_angvel,
              stand_joint_angles, stand_joint_change, stand_pitch, stand_roll, stand_adduction]
