# PPO hyperparameters, rl-baselines3-zoo format (read by train/training/hyperparams.py).
# Tuned on IRS/YawTracking-v1 (docs/guide/training.md, "What is known about the
# learning problem"): a small initial action std (log_std_init -2, std 0.14 on the
# [-1, 1] command) instead of SB3's 1.0, which makes a chattering policy; an
# observation history of 8 steps (the DAC is a dynamic controller: with the
# last front commands, rear commands and yaw rates a memoryless policy can
# represent it); a short discount (the rear command acts within ~50 ms).
IRS/YawTracking-v1:
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: lin_1e-3
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2, ortho_init=True, activation_fn=nn.Tanh,
                       net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {history: 8}

# The ideal-steer rung: no servo, no delay; a memoryless policy can do well,
# the history is kept so that policies compare across envs.
IRS/BicycleYaw-v1:
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: lin_1e-3
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2, ortho_init=True, activation_fn=nn.Tanh,
                       net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {history: 8}

# On the treadmill the episode can end early (off the belt); the longer
# discount lets the value see the off-belt penalty coming.
IRS/Treadmill-v1:
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.9
  learning_rate: lin_1e-3
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2, ortho_init=True, activation_fn=nn.Tanh,
                       net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs: {history: 8}
