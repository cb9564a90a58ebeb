# @package env.imitation
# Track the six sagittal joints (hip flexion, knee, ankle per side; paper 002).
joints: [hip_flexion_r, knee_angle_r, ankle_angle_r, hip_flexion_l, knee_angle_l, ankle_angle_l]
