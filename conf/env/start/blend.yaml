# @package env
# Starts anywhere between the standing keyframe and the cycle's pose (blend drawn in [0, 1]),
# the velocities scaled with the blend: a standing start begins the gait clock at its phase.
reference_init: 1.0
reference_init_blend: [0.0, 1.0]
