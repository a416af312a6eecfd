# The paper-style benchmark of irs-gym as a sweep: `irs-sweep` (this file is its default).
#
# Cells (see train/sweep/cells.py):
#   training   algorithms x training_conditions x seeds = 6 x 3 x 3 = 54 irs-train runs
#   evaluation one batch per trained run (after its training cell) and one per baseline:
#              the whole grid below for that controller = 54 + 13 = 67 batches
# The report gives each algorithm/condition as the mean over its 3 training seeds
# with a 95 % t-interval, beside the scripted baselines.
#
# Quick edits on the command line: --algos, --seeds, --timesteps, --conditions,
# --speeds, --maneuvers, --eval-seeds, --baselines (see irs-sweep --help).
name: paper
env_id: IRS/YawTracking-v1

# Training seeds: every algorithm and condition is trained once per seed.
seeds: [0, 1, 2]

# Env steps per training run; null: each hyperparameter file's n_timesteps
# (train/hyperparams/<algo>.yml).
timesteps: null

# name -> irs-train settings (algo, residual, residual_scale, hyperparams,
# hyperparams_file, env_kwargs, timesteps, resources, optional).
algorithms:
  ppo: {algo: ppo}
  sac: {algo: sac}
  td3: {algo: td3}
  a2c: {algo: a2c}
  recurrentppo: {algo: recurrentppo, optional: true}   # needs sb3-contrib (irs-gym[contrib])
  ppo_residual: {algo: ppo, residual: dac}             # a learned correction on top of DAC

# name -> env options of the training env (on top of the hyperparameter file's
# env_kwargs, e.g. the observation history). Evaluation always uses the
# protocol's plant conditions (evaluation.conditions below).
training_conditions:
  # the design speed, nominal car, exact yaw rate
  fixed_speed: {speed: 3.0}
  # a speed drawn per episode over the evaluation range
  speed_randomization: {speed: [2.0, 4.5]}
  # speed randomization plus the as-built protocol as domain randomization:
  # every chassis and servo parameter drawn per episode from what identifying
  # it on the testbed leaves (the AS_BUILT preset), sensor-arm yaw rate with
  # 0.01 rad/s noise (train/evaluation/protocol.py, CONDITIONS["as_built"]);
  # nothing of as_built_ood is seen in training
  parameter_randomization:
    speed: [2.0, 4.5]
    randomize: as_built
    sensor_arm: true
    yaw_rate_noise: 0.01

# Scripted controllers evaluated on the same grid: every one the suite ships
# (baselines.list_policies()).
baselines: [open_loop, feedforward, feedforward_filtered, yaw_feedback, p, p_tuned, dac,
            dac_inverse, dac_no_actuator, scheduled_dac, adaptive_dac, robust_dac, dac_oracle]

# The evaluation grid of every controller (train.evaluate.EvalSettings).
evaluation:
  speeds: [2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5, 3.75, 4.0, 4.25, 4.5]
  maneuvers: [sine, step, chirp, sine_large, lane_change]
  conditions: [nominal, as_built, as_built_ood]   # as_built_ood at its own 1.5 and 5.0 m/s
  seeds: 20                # test cars per as-built cell (the nominal car is one)
  seed: 5000000            # the first test car: no training run draws seeds >= 1000000
  trace_speeds: [3.0, 3.5]
  frequency: true
  frequency_speeds: [3.0, 3.5]

# Other irs-train settings of every training run (train.train.TrainConfig).
train:
  eval_freq: 25000
  checkpoint_freq: 100000
  tensorboard: true

# What one cell asks the scheduler for (Ray resources). A training cell
# uses one core (torch threads = num_cpus, the native vector env in one
# process); give an algorithm its own, e.g. `sac: {algo: sac, resources:
# {num_cpus: 1, num_gpus: 0.25}}`, to train it on a GPU where the cluster has
# one (on the CPU where it has none).
resources:
  train: {num_cpus: 1, num_gpus: 0}
  eval: {num_cpus: 1}

# A cell that raises is tried 1 + max_retries times per invocation, then
# recorded as failed; running the sweep again retries it.
max_retries: 2
