# The sac recipe on SBX's JAX SAC: the same values, a cheaper gradient step on a CPU
# (perf/learner_cost.py measures it against SB3's).
description: SBX (JAX) SAC, 128x128 MLP, 4 envs at 100 ms, body-frame goal, 10 min; the sac recipe on SBX
algo: sbx-sac
env: WMR/PoseRegulation-v0
num_envs: 4
n_timesteps: 2000000
time_budget_min: 10
config:
  # a 100 ms period halves the steps over which an episode's credit travels, and the goal in
  # the robot's frame makes driving to it a linear function of the observation
  control_period: 0.1
  tau: 30.0
  reference: centre
  start_half_width: 5.0
  include_body_goal: true
hyper:
  policy: MlpPolicy
  gamma: 0.99
  learning_rate: 0.0003
  # what its time budget fills, not 1M transitions pre-allocated in every checkpoint
  buffer_size: 500000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch: [128, 128]
eval:
  every: 20000
  episodes: 32
  benchmark_episodes: 100
