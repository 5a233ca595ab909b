# PPO on the flat task, from RL Zoo's tuned continuous-control PPO (its PyBullet/MuJoCo
# settings): normalised observations and rewards, 10 epochs, GAE 0.95, separate 256x256 actor
# and critic without orthogonal init, a small initial action std (log_std_init -1: std 0.37
# of the limits), so early episodes are not pure noise, and RL Zoo's linear learning-rate
# decay, without which the evaluations kept swinging to the end. 64 envs x 128 steps: each
# policy forward pass serves 64 env steps, so the run collects several times the steps of 16.
# Two task settings make it learn in minutes: the goal in the robot's frame in the
# observation (include_body_goal), and a 100 ms period, which halves the steps an episode's
# credit must travel.
description: PPO + VecNormalize, 256x256, 64 envs x 128-step rollouts, linear lr decay, at 100 ms, body-frame goal, 20 min
algo: ppo
env: WMR/PoseRegulation-v0
# the learning rate decays to 0 at n_timesteps, unless the time budget stops the run first
num_envs: 64
n_timesteps: 4000000
time_budget_min: 20
config:
  control_period: 0.1
  tau: 30.0
  reference: centre
  start_half_width: 5.0
  include_body_goal: true
normalize:
  norm_obs: true
  norm_reward: true
hyper:
  policy: MlpPolicy
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_0.0003
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    log_std_init: -1.0
    ortho_init: false
    net_arch: {pi: [256, 256], vf: [256, 256]}
eval:
  every: 100000
  # PPO's evaluations swing by 10-20 points from one to the next: the best model is picked on
  # a suite large enough to rank them
  episodes: 128
  benchmark_episodes: 100
