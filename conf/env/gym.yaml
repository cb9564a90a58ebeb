# Any gymnasium id through TorchRL's GymEnv, e.g. env.id=Hopper-v5.
name: gym
factory: loco.envs.gym:make_gym_env
id: Pendulum-v1
kwargs: {}
max_episode_steps: null   # null: the gymnasium default
obs_norm: false           # ObservationNorm with stats from random steps
obs_norm_steps: 1000
