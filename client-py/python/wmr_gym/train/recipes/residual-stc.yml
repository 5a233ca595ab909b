# SAC learning a bounded correction added to the server-side STC command: it starts at STC's
# performance and may only improve on it. Trained on time-varying disturbances: STC rejects a
# constant d exactly but lags a varying one, while the odometry in the observation shows d(t)
# one step late, so a correction can feed the disturbance forward.
description: SAC residual on STC (correction up to 0.3 of the limits), trained on random sinusoidal disturbances, 20 min
algo: sac
env: WMR/PoseRegulation-v0
num_envs: 4
n_timesteps: 2000000
time_budget_min: 20
config:
  control_period: 0.05
  tau: 30.0
  reference: centre
  start_half_width: 5.0
  residual: stc
  residual_scale: 0.3
  # an offset as the default task's random constant d, plus two sinusoids per episode of up to
  # 0.1 (m/s, rad/s) at 0.1-1 Hz
  disturbance:
    kind: random_sinusoids
    low: [-0.15, -0.15]
    high: [0.15, 0.15]
    terms: 2
    amplitude: [0.1, 0.1]
    frequency_hz: [0.1, 1.0]
  # No shaping: STC follows a plan that arrives at tau, and shaping pays for arriving earlier,
  # which a correction can only buy by fighting the tracking (measured: 1 cm / 1 deg success on
  # the sinusoids evaluation fell from STC's 56 % to 9-19 %). Instead a dense charge on STC's
  # tracking error |z - z^d| (the correction that helps STC track pays at once), the success
  # bonus within 1 cm / 1 deg (STC's own precision), and a small charge on the correction, so
  # STC's command is kept wherever a correction does not pay. (With the bonus and correction
  # terms alone, 20 min of SAC reached 65 % vs STC's 67 % on held-out sinusoid episodes.)
  success: {position_m: 0.01, heading_deg: 1.0}
  reward: {shaping: 0.0, tracking: 10.0, correction: 0.02}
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
  # the best model is selected on time-varying disturbances at STC's own precision
  suite: sinusoids
  tolerance_cm: 1.0
  tolerance_deg: 1.0
  every: 20000
  episodes: 32
  benchmark_episodes: 100
