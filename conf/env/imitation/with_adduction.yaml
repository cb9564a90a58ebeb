# @package env.imitation
# Track the sagittal joints and the hip adductions (the 3D body's lateral balance).
joints: [hip_flexion_r, hip_adduction_r, knee_angle_r, ankle_angle_r,
         hip_flexion_l, hip_adduction_l, knee_angle_l, ankle_angle_l]
