# RL Baselines3 Zoo hyperparameters for TD3 on the wmr-gym ids (one entry per id, as the zoo's
# hyperparams/td3.yml): python -m rl_zoo3.train --algo td3 --env WMR/PoseRegulation-v0
#   --gym-packages wmr_gym --conf-file "$(python -c 'import wmr_gym.zoo as z; print(z.conf_file("td3"))')"
# The values are those of the package's td3 recipe (Gaussian action noise 0.1); the replay
# buffer holds the whole step budget. Observations are normalised (VecNormalize, saved as
# ENV/vecnormalize.pkl, which wmr-benchmark --policy RUN_FOLDER applies). Monitor records
# is_success per episode.

WMR/PoseRegulation-v0: &td3
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 4
  normalize: {norm_obs: true, norm_reward: false}
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[256, 256])"

WMR/PoseRegulation-random-v0: *td3

WMR/PoseRegulation-constant-v0: *td3

WMR/PoseRegulation-sinusoids-v0: *td3

WMR/PoseRegulation-random-constant-v0: *td3

WMR/PoseRegulation-noise-v0: *td3

WMR/PoseRegulation-residual-stc-v0: *td3
