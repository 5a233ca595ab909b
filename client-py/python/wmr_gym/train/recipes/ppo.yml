# PPO on the flat task, RL Zoo-like values (8 envs x 256 steps per rollout).
description: PPO, 256x256 MLP, 8 envs x 256-step rollouts at 50 ms, 20 min
algo: ppo
env: WMR/PoseRegulation-v0
num_envs: 8
n_timesteps: 10000000
time_budget_min: 20
config:
  control_period: 0.05
  tau: 30.0
  reference: centre
  start_half_width: 5.0
hyper:
  policy: MlpPolicy
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [256, 256]
eval:
  every: 50000
  episodes: 32
  benchmark_episodes: 100
