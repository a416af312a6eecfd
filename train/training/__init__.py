"""Training Stable-Baselines3 policies on the IRS envs (the job of ``irs-train``).

==================================  ========================================================
:mod:`~train.training.session`      :func:`~train.training.session.run_training` and
                                    :func:`~train.training.session.resume_training`
:mod:`~train.training.config`       :class:`~train.training.config.TrainConfig`, one run's settings
:mod:`~train.training.build`        the pieces of a session: env options, callbacks, logger
:mod:`~train.training.runs`         the run folder: layout, sessions, lock, reading it back
:mod:`~train.training.loading`      loading a run's files, checked; where a resume starts
:mod:`~train.training.logs`         logs, checkpoints, evaluations written whole (kill-safe)
:mod:`~train.training.hyperparams`  the rl-baselines3-zoo hyperparameter files
:mod:`~train.training.algos`        the algorithms by command-line name
:mod:`~train.training.envs`         building IRS envs by id (single and native vector)
:mod:`~train.training.env_options`  env options on the command line and in run folders
:mod:`~train.training.vec_env`      the SB3 adapter of the native vector envs
:mod:`~train.training.residual`     residual policies on a scripted controller
==================================  ========================================================
"""
