# Massively parallel PPO (Rudin et al., "Learning to Walk in Minutes Using Massively
# Parallel Deep Reinforcement Learning", CoRL 2021) on the native vector env; same
# format as ppo.yml (train/training/hyperparams.py). Use it with
#   irs-train --hyperparams-file train/hyperparams/ppo_big_batch.yml --threads 2 ...
# 256 envs x 64 steps = 16,384 steps per rollout, 4 minibatches of 4,096, 5 epochs:
# 20 gradient steps per rollout (the shipped ppo.yml takes 80 per 2,048 steps).
# Against ppo.yml it is worse at 1M steps (as_built IQM 8.0 % vs 6.1 %, seed 0) but
# keeps improving where ppo.yml is flat from ~75k steps: 4.7 % at 10M, its evaluation
# return still rising at 8M. Hence the 10M budget. The other values are ppo.yml's
# (small initial std, history 8, short discount).
# Threads: env.step is about 5 % of the wall time, the networks are the rest. On an idle
# 2-core machine 2 torch threads train faster than 1 (108k vs 79k env-steps/s); with the
# other core busy 2 threads are three times slower than 1 (30k vs 90k). So --threads 2
# only where nothing else runs (irs-bench --full gives such a run both cores), else 1
# (python benchmarks/train_throughput.py [--busy] measures both on your machine).
IRS/YawTracking-v1:
  n_timesteps: !!float 1e7
  policy: MlpPolicy
  n_envs: 256
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 64
  batch_size: 4096
  n_epochs: 5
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

IRS/BicycleYaw-v1:
  n_timesteps: !!float 1e7
  policy: MlpPolicy
  n_envs: 256
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 64
  batch_size: 4096
  n_epochs: 5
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
