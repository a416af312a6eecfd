# TD3 hyperparameters, rl-baselines3-zoo format (read by train/training/hyperparams.py).
# Small Gaussian exploration noise (0.05 of the [-1, 1] command): large noise
# chatters like SB3's default PPO std. Starting values, not a tuned set.

IRS/YawTracking-v1:
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 4
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 1e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.95
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.05
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs: {history: 8}

IRS/BicycleYaw-v1:
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 4
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 1e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.95
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.05
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs: {history: 8}

IRS/Treadmill-v1:
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 4
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 1e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.95
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.05
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs: {history: 8}
