# SAC with Hindsight Experience Replay on the goal env (Dict observations), at HighwayEnv
# parking-v0's published SAC + HER settings: gamma 0.95, learning rate 1e-3, 3 x 256, soft
# updates at 0.05, 4 future goals per transition.
description: SAC + HER (future, 4 goals) on WMR/PoseRegulationGoal-v0, parking-v0 settings, 3x256, 100 ms, 20 min
algo: sac
env: WMR/PoseRegulationGoal-v0
num_envs: 4
n_timesteps: 2000000
time_budget_min: 20
config:
  # gamma 0.95 looks ~20 steps ahead: at 100 ms that is 2 s of a 30 s episode, and a relabelled
  # goal is at most 300 steps on
  control_period: 0.1
  tau: 30.0
  reference: centre
  start_half_width: 5.0
hyper:
  policy: MultiInputPolicy
  gamma: 0.95
  learning_rate: 0.001
  # what the 20 min budget fills at 100 ms (some 10^5 steps), not 1M transitions pre-allocated
  # (~124 MB in every checkpoint's replay buffer, however early)
  buffer_size: 200000
  # HER samples whole episodes: every env must have ended one (300 steps at 100 ms) first
  learning_starts: 2000
  batch_size: 256
  tau: 0.05
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs:
    n_sampled_goal: 4
    goal_selection_strategy: future
  policy_kwargs:
    net_arch: [256, 256, 256]
eval:
  every: 20000
  episodes: 32
  benchmark_episodes: 100
