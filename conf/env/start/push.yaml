# @package env
# Starts at any pose between standing and the cycle's, moving at a drawn fraction of the
# gait's speed whatever the pose (a push from behind), early in the cycle, the pelvis as
# measured: what a pose or speed curriculum (env/curriculum) paces toward rest.
reference_init: 1.0
reference_init_blend: [0.0, 1.0]
reference_init_vel_scale: [0.0, 1.0]
reference_init_vel_blend: false
reference_init_phase: [0.0, 0.1]
reference_init_pelvis: true
