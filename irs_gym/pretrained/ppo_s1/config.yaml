irs_train:
  algo: ppo
  env_id: IRS/YawTracking-v1
  timesteps: 100000
  seed: 1
  n_envs: null
  vec: native
  env_kwargs:
    speed:
    - 2.0
    - 4.5
    randomize: as_built
    sensor_arm: true
    yaw_rate_noise: 0.01
  hyperparams: {}
  hyperparams_file: null
  residual: null
  residual_scale: 0.3
  eval_maneuver: sine
  eval_freq: 20000
  eval_episodes: 4
  checkpoint_freq: 100000
  out: .
  runs_dir: runs
  torch_threads: 1
  device: cpu
  progress_bar: false
  tensorboard: true
  verbose: 0
resolved:
  timesteps: 100000
  n_envs: 8
  run_dir: .
  num_timesteps: 100352
hyperparams:
  n_timesteps: 300000.0
  policy: MlpPolicy
  n_envs: 8
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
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
  policy_kwargs: dict(log_std_init=-2, ortho_init=True, activation_fn=nn.Tanh, net_arch=dict(pi=[64,
    64], vf=[64, 64]))
  env_kwargs:
    history: 8
env_id: IRS/YawTracking-v1
env_kwargs:
  history: 8
  speed:
  - 2.0
  - 4.5
  randomize: as_built
  sensor_arm: true
  yaw_rate_noise: 0.01
env_options:
  vehicle: irs2
  plant_vehicle: null
  speed:
  - 2.0
  - 4.5
  driver: random
  driver_options: null
  reference: null
  randomize: as_built
  yaw_rate_noise: 0.01
  sensor_arm: true
  yaw_rate_filter: 0.0
  control_period: 0.01
  episode_length: 10.0
  history: 8
  chain: full
  rate_limit: null
  saturation: null
  tire_model: null
  tire_shape: null
  friction_coefficient: null
  reward: null
  sideslip_limit: null
  sideslip_penalty: 10.0
  privileged: false
eval_env_kwargs:
  history: 8
  speed:
  - 2.0
  - 4.5
  randomize: as_built
  sensor_arm: true
  yaw_rate_noise: 0.01
  driver: sine
  driver_options:
    amplitude: 0.3
    frequency: 0.5
  episode_length: 10.0
residual: null
normalize:
  norm_obs: true
  norm_reward: true
sessions:
- session: 0
  status: finished
  pid: 8743
  host: vm
  started: '2026-12-24T02:51:21'
  seed: 1
  start_timesteps: 0
  resumed_from: null
  files:
    monitor: monitor.csv
    progress: progress.csv
    evaluations: evaluations.npz
  end_timesteps: 100352
  wall_s: 10.42
