# Paper 004's normalised Stand score as reward (Eq. 1-8):
# Norm. Score = R_alive + R_GRF - Cost / sum(cost weights).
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
