# @package env
# Every episode from the body's standing keyframe (papers 000, 002, 004).
reference_init: 0.0
