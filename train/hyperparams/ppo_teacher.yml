# The teacher of the teacher-student contender (train/training/distill.py): the
# big-batch PPO of ppo_big_batch.yml whose policy and value both see the episode's true
# car (the env's privileged option: a Dict observation, hence MultiInputPolicy) beside
# the usual observation. Same format as ppo.yml (train/training/hyperparams.py):
#   irs-train --hyperparams-file train/hyperparams/ppo_teacher.yml --as-built --speed 2.0 4.5
IRS/YawTracking-v1:
  n_timesteps: !!float 1e7
  policy: MultiInputPolicy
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
  env_kwargs: {history: 8, privileged: true}
