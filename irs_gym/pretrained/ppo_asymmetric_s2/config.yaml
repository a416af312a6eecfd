irs_train:
  algo: ppo
  env_id: IRS/YawTracking-v1
  timesteps: null
  seed: 2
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
  eval_freq: 100000
  eval_episodes: 4
  checkpoint_freq: 100000
  out: .
  runs_dir: runs
  torch_threads: 2
  device: cpu
  progress_bar: false
  tensorboard: true
  verbose: 0
resolved:
  timesteps: 10000000
  n_envs: 256
  run_dir: .
  num_timesteps: 10010624
hyperparams:
  n_timesteps: 10000000.0
  policy: AsymmetricMultiInputPolicy
  n_envs: 256
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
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
  policy_kwargs: dict(log_std_init=-2, ortho_init=True, activation_fn=nn.Tanh, net_arch=dict(pi=[64,
    64], vf=[64, 64]))
  env_kwargs:
    history: 8
    privileged: true
env_id: IRS/YawTracking-v1
env_kwargs:
  history: 8
  privileged: true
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
  privileged: true
eval_env_kwargs:
  history: 8
  privileged: true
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
  pid: 11614
  host: vm
  started: '2026-12-24T06:45:38'
  seed: 2
  start_timesteps: 0
  resumed_from: null
  files:
    monitor: monitor.csv
    progress: progress.csv
    evaluations: evaluations.npz
  end_timesteps: 10010624
  wall_s: 122.65
