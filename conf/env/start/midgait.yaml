# @package env
# Every episode mid-gait at a drawn phase of the measured cycle, the stance foot planted
# (reference state initialisation, DeepMimic; not in the papers).
reference_init: 1.0
reference_init_blend: 1.0
reference_init_vel_scale: 1.0
