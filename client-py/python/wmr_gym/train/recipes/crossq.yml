# SBX's CrossQ: batch-normalised critics and no target networks, so it learns with one gradient
# step per env step where SAC wants more. At its default widths (1024x1024 critics) an update
# costs 11x SB3 SAC's 128x128 one on a CPU; at these, 1.8x (perf/learner_cost.py prints
# both).
description: SBX CrossQ, actor 128x128, critics 256x256, 4 envs at 50 ms, 20 min
algo: sbx-crossq
env: WMR/PoseRegulation-v0
num_envs: 4
n_timesteps: 2000000
time_budget_min: 20
config:
  control_period: 0.05
  tau: 30.0
  reference: centre
  start_half_width: 5.0
hyper:
  policy: MlpPolicy
  gamma: 0.99
  learning_rate: 0.001
  # what its time budget fills, not 1M transitions pre-allocated in every checkpoint
  buffer_size: 500000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  policy_delay: 3
  ent_coef: auto
  policy_kwargs:
    net_arch: {pi: [128, 128], qf: [256, 256]}
eval:
  every: 20000
  episodes: 32
  benchmark_episodes: 100
