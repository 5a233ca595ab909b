# SAC on the flat task (WMR/PoseRegulation-v0), RL Zoo-like values for continuous control.
# Every key can be overridden: `--hyper KEY=VALUE`, `--config KEY=JSON`, `--timesteps`, ...
description: SAC, 128x128 MLP, 4 envs at 100 ms, body-frame goal, 20 min; the recipe of pretrained:sac
algo: sac
env: WMR/PoseRegulation-v0
num_envs: 4
n_timesteps: 2000000
time_budget_min: 20
# task config of the training env (session config keys, validated by the server)
config:
  # a 100 ms period halves the steps over which an episode's credit travels, and the goal in
  # the robot's frame makes driving to it a linear function of the observation
  control_period: 0.1
  tau: 30.0
  reference: centre
  start_half_width: 5.0
  include_body_goal: true
# keyword arguments of the SB3 algorithm (policy is its first argument)
hyper:
  policy: MlpPolicy
  gamma: 0.99
  learning_rate: 0.0003
  # what the 20 min budget fills (pretrained:sac: 500k steps), not 1M transitions
  # pre-allocated (~124 MB in every checkpoint's replay buffer, however early)
  buffer_size: 500000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  # 128x128 halves the cost of a gradient step against 256x256 (5 vs 10 ms on one thread
  # here) at equal learning per step, so it learns about twice as fast in wall time
  policy_kwargs:
    net_arch: [128, 128]
# periodic evaluation on a fixed random suite (seed + 1) and the closing benchmark
eval:
  every: 20000
  episodes: 32
  benchmark_episodes: 100
