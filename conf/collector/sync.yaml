# TorchRL's single-process Collector.
name: sync
num_workers: 1
init_random_frames: 1000   # frames collected with uniform random actions first (off-policy recipes)
