# SAC hyperparameters, rl-baselines3-zoo format (read by train/training/hyperparams.py).
# SAC is about ten times slower per step than PPO on CPU (docs/guide/training.md); these are
# reasonable starting values (small initial std, short discount, history 8), not
# a tuned set: irs-bench --full reports what they give.

IRS/YawTracking-v1:
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 4
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.95
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: "dict(log_std_init=-3, net_arch=[256, 256])"
  env_kwargs: {history: 8}

IRS/BicycleYaw-v1:
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 4
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.95
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: "dict(log_std_init=-3, net_arch=[256, 256])"
  env_kwargs: {history: 8}

IRS/Treadmill-v1:
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 4
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.95
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: "dict(log_std_init=-3, net_arch=[256, 256])"
  env_kwargs: {history: 8}
