# RL Baselines3 Zoo hyperparameters for SAC on the wmr-gym ids (one entry per id, as the zoo's
# hyperparams/sac.yml): python -m rl_zoo3.train --algo sac --env WMR/PoseRegulation-v0
#   --gym-packages wmr_gym --conf-file "$(python -c 'import wmr_gym.zoo as z; print(z.conf_file("sac"))')"
# The values are those of the package's sac recipe (pretrained:sac); the replay buffer holds
# the whole step budget (n_timesteps), no more. Observations are normalised (VecNormalize,
# saved as ENV/vecnormalize.pkl, which wmr-benchmark --policy RUN_FOLDER applies); rewards are
# not (the return is the benchmark's measure). Monitor records is_success per episode.

WMR/PoseRegulation-v0: &sac
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 4
  normalize: {norm_obs: true, norm_reward: false}
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  learning_rate: 0.0003
  buffer_size: 500000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[128, 128])"

WMR/PoseRegulation-random-v0: *sac

WMR/PoseRegulation-constant-v0: *sac

WMR/PoseRegulation-sinusoids-v0: *sac

WMR/PoseRegulation-random-constant-v0: *sac

WMR/PoseRegulation-noise-v0: *sac

WMR/PoseRegulation-residual-stc-v0: *sac

# HER on the goal env (Dict observations): no VecNormalize, as HER relabels the raw goals
WMR/PoseRegulationGoal-v0:
  n_timesteps: 500000
  policy: MultiInputPolicy
  n_envs: 4
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  learning_rate: 0.0003
  buffer_size: 500000
  # HER samples whole episodes: every env must have ended one (600 steps at 50 ms) first
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  ent_coef: auto
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(n_sampled_goal=4, goal_selection_strategy='future')"
  policy_kwargs: "dict(net_arch=[128, 128])"
