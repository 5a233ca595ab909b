# SAC with Hindsight Experience Replay on the goal env (Dict observations).
description: SAC + HER (future, 4 goals) on WMR/PoseRegulationGoal-v0, MultiInputPolicy 128x128, 20 min
algo: sac
env: WMR/PoseRegulationGoal-v0
num_envs: 4
n_timesteps: 2000000
time_budget_min: 20
config:
  control_period: 0.05
  tau: 30.0
  reference: centre
  start_half_width: 5.0
hyper:
  policy: MultiInputPolicy
  gamma: 0.99
  learning_rate: 0.0003
  # what the 20 min budget fills (pretrained:sac: 500k steps), not 1M transitions
  # pre-allocated (~124 MB in every checkpoint's replay buffer, however early)
  buffer_size: 500000
  # HER samples whole episodes: every env must have ended one (600 steps at 50 ms) first
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs:
    n_sampled_goal: 4
    goal_selection_strategy: future
  policy_kwargs:
    net_arch: [128, 128]
eval:
  every: 20000
  episodes: 32
  benchmark_episodes: 100
