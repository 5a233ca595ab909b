# RL Baselines3 Zoo hyperparameters for PPO on the wmr-gym ids (one entry per id, as the zoo's
# hyperparams/ppo.yml): python -m rl_zoo3.train --algo ppo --env WMR/PoseRegulation-v0
#   --gym-packages wmr_gym --conf-file "$(python -c 'import wmr_gym.zoo as z; print(z.conf_file("ppo"))')"
# The values are those of the package's ppo recipe (8 envs x 256-step rollouts at 50 ms), with
# observations and rewards normalised as the zoo does for continuous control (VecNormalize,
# saved as ENV/vecnormalize.pkl; wmr-benchmark --policy RUN_FOLDER applies the observation
# statistics). Monitor records is_success per episode.

WMR/PoseRegulation-v0: &ppo
  n_timesteps: 2000000
  policy: MlpPolicy
  n_envs: 8
  normalize: {norm_obs: true, norm_reward: true}
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[256, 256])"

WMR/PoseRegulation-random-v0: *ppo

WMR/PoseRegulation-constant-v0: *ppo

WMR/PoseRegulation-sinusoids-v0: *ppo

WMR/PoseRegulation-random-constant-v0: *ppo

WMR/PoseRegulation-noise-v0: *ppo

WMR/PoseRegulation-residual-stc-v0: *ppo
