# A2C hyperparameters, rl-baselines3-zoo format (read by train/training/hyperparams.py).
# The PPO choices (log_std_init -2, history 8, short discount) with A2C's
# short rollouts. Starting values, not a tuned set.

IRS/YawTracking-v1:
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 16
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: lin_7e-4
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_advantage: false
  policy_kwargs: "dict(log_std_init=-2, ortho_init=True, activation_fn=nn.Tanh,
                       net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {history: 8}

IRS/BicycleYaw-v1:
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 16
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: lin_7e-4
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_advantage: false
  policy_kwargs: "dict(log_std_init=-2, ortho_init=True, activation_fn=nn.Tanh,
                       net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {history: 8}

IRS/Treadmill-v1:
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 16
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: lin_7e-4
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_advantage: false
  policy_kwargs: "dict(log_std_init=-2, ortho_init=True, activation_fn=nn.Tanh,
                       net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {history: 8}
