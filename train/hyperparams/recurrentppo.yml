# RecurrentPPO (sb3-contrib) hyperparameters, rl-baselines3-zoo format.
# The LSTM keeps its own memory, so a shorter observation history (4) is kept.
# Starting values from the PPO set, not a tuned set.

IRS/YawTracking-v1:
  n_timesteps: !!float 3e5
  policy: MlpLstmPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: lin_1e-3
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2, ortho_init=True, lstm_hidden_size=64,
                       enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"
  env_kwargs: {history: 4}

IRS/BicycleYaw-v1:
  n_timesteps: !!float 3e5
  policy: MlpLstmPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: lin_1e-3
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2, ortho_init=True, lstm_hidden_size=64,
                       enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"
  env_kwargs: {history: 4}

IRS/Treadmill-v1:
  n_timesteps: !!float 3e5
  policy: MlpLstmPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: lin_1e-3
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2, ortho_init=True, lstm_hidden_size=64,
                       enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"
  env_kwargs: {history: 4}
