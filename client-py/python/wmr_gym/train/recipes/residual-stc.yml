# SAC learning a bounded correction added to the server-side STC command: it starts at STC's
# performance and may only improve on it (effort, noise, time-varying disturbances).
description: SAC residual on STC (correction scale 0.2), 4 envs at 50 ms
algo: sac
env: WMR/PoseRegulation-v0
num_envs: 4
n_timesteps: 200000
config:
  control_period: 0.05
  tau: 30.0
  reference: centre
  start_half_width: 5.0
  residual: stc
  residual_scale: 0.2
hyper:
  policy: MlpPolicy
  gamma: 0.99
  learning_rate: 0.0003
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]
eval:
  every: 20000
  episodes: 32
  benchmark_episodes: 100
