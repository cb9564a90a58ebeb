# TorchRL's MultiSyncCollector: num_workers processes step their envs in parallel.
name: multi
num_workers: 2
init_random_frames: 1000
