# TD3 on the flat task (what `--algo td3` trains), Gaussian action noise as in RL Zoo.
description: TD3, 256x256 MLP, 4 envs at 50 ms, normal action noise 0.1
algo: td3
env: WMR/PoseRegulation-v0
num_envs: 4
n_timesteps: 300000
config:
  control_period: 0.05
  tau: 30.0
  reference: centre
  start_half_width: 5.0
hyper:
  policy: MlpPolicy
  gamma: 0.99
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_kwargs:
    net_arch: [256, 256]
eval:
  every: 20000
  episodes: 32
  benchmark_episodes: 100
