# SAC learning a bounded correction on top of STC that acts on the EKF's pose estimate with its
# disturbance estimate fed forward (the benchmark's stc+ekf+ff), under Gaussian pose noise. The
# observation reports the estimate instead of the noisy measurement, so the policy reads what
# the baseline reads. It starts at STC+EKF's precision and is trained on random constant d and
# noise levels around the noise suite's, so it is not tuned to that suite's episodes.
description: SAC residual on STC+EKF+ff (correction up to 0.1 of the limits) under 1 cm / 1 deg pose noise, 15 min
algo: sac
env: WMR/PoseRegulation-v0
num_envs: 4
n_timesteps: 2000000
time_budget_min: 15
config:
  control_period: 0.05
  tau: 30.0
  reference: centre
  start_half_width: 5.0
  residual: stc
  residual_scale: 0.1
  estimator: ekf
  feedforward: true
  observe_estimate: instead
  disturbance:
    kind: random_constant
    low: [-0.2, -0.2]
    high: [0.2, 0.2]
  noise: {position_std: 0.01, heading_std: 0.01745}
  # as residual-stc: a dense charge on STC's tracking error, the success bonus at STC's own
  # precision and a charge on the correction, so STC's command is kept where a correction
  # does not pay
  success: {position_m: 0.01, heading_deg: 1.0}
  reward: {shaping: 0.0, tracking: 10.0, correction: 0.05}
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
    net_arch: [128, 128]
eval:
  # the best model is selected on noisy episodes at 1 cm / 1 deg
  suite: noise
  tolerance_cm: 1.0
  tolerance_deg: 1.0
  every: 20000
  episodes: 32
  benchmark_episodes: 100
