# AmputeeWalk (paper 002) on the transfemoral amputee (15 muscles + powered knee/ankle).
name: amputee_walk
factory: loco.envs.mujoco_batch:make_loco_env
task: amputee_walk
body: transfemoral_amputee  # assets/models/bodies/<body>.yaml (or a path to your own)
terrain: flat               # flat | uneven (paper 002 Table 2.3 terrain)
mjcf: null                  # override the scene file (e.g. transfemoral_amputee_strong.xml)
foot_contact: null          # e.g. {condim:4,friction:[0.8,0.02,0.0001]}: torsional friction on the feet (loco/envs/foot_contact.py)
max_qvel: 500.0            # |qvel| above this ends a world's episode as unstable (random prosthesis commands reach ~140 rad/s)
obs_exclude: []            # observation groups left out of `observation` (e.g. [v_tgt])
obs_norm: false            # standardise observations by fixed task statistics (loco.envs.obs_norm;
                           #   +env.obs_norm_steps=N random-excitation steps, default 200)
num_worlds: 1               # worlds stepped per env (batch_size [N]); N frames per env step
control_dt: 0.01            # s per action
max_episode_steps: 1000
fall_height: 0.6            # m, pelvis height that ends the episode ("alive", Eq. 3.2)
init_noise: 0.0
reference_init: 0.0         # probability that a reset starts mid-gait at a random reference phase
                            # (DeepMimic's reference state initialisation; 0 = paper 002: standing)
reference_init_speed: 1.2   # m/s forward pelvis velocity of such a start (assumed walking speed),
                            #   used only with reference_init_plant: false
reference_init_plant: true  # move the pelvis so the stance foot stands still (false: at
                            #   reference_init_speed, the stance foot sliding; before 2026-12-17)
reference_init_vel_scale: 1.0  # scale of such a start's velocities (or [lo, hi] drawn per start;
                            #   0: the reference pose at rest)
reference_init_blend: 1.0   # fraction of the way from the standing pose to the reference pose
                            #   (or [lo, hi]); velocities scale with it (0: standing)
reference_init_vel_blend: true  # false: velocities at the velocity scale whatever the blend
                            #   (blend 0: the standing pose moving at the gait's speed)
reference_init_phase: [0.0, 1.0]  # where a start's phase is drawn (cycle fraction or [lo, hi],
                            #   wrapping past 1; phase 0: left heel strike)
reference_init_pelvis: false  # true: the pelvis at the measured roll/pitch/yaw and rates of the
                            #   start phase (level, a plant throws the body sideways at up to 1.1 m/s)
observe_phase: false        # true: add a `phase` group (sin, cos of the gait phase); not in
                            # paper 002's Table 3.1, needed by algo.bc_pretrain
gait_reference: null        # path for loco.data.reference.load_gait_reference (null: its default)
gait_reference_array: null  # or inline {names: [...], positions: [[...]], velocities: [[...]]}
imitation:
  joints: [hip_flexion_r, knee_angle_r, ankle_angle_r, hip_flexion_l, knee_angle_l, ankle_angle_l]
  alpha_pos: 10.0           # 1/rad^2 in exp(-alpha L) (Eq. 3.3; not given in paper 002: assumed)
  alpha_vel: 0.1            # s^2/rad^2 (assumed)
  phase0: 0.0               # gait phase at reset
  max_error: null           # rad: end the episode when the RMS joint error exceeds it
                            #   (DeepMimic early termination; not in paper 002)
  error_window: 0.0         # s: that error is the smallest over reference phases this near
                            #   the clock (tolerates a gait that lags or leads the cycle)
reward:
  terms:                    # Eq. 3.4: 0.6 imitation + 0.4 goal
    imitation_pos: 0.6
    imitation_vel: 0.6
    distance: 0.4
    alive: 0.4
  normalise: []
