"""The programs of irs-gym: training, evaluation, benchmark report, sweeps.

Subpackages by job, bottom-up:

=======================  ====================================================================
:mod:`train.common`      command-line plumbing, file writers, versions
:mod:`train.training`    SB3 training: run folders, hyperparameters, algorithms, vector envs,
                         residual policies (``irs-train``)
:mod:`train.evaluation`  the evaluation protocol, rollouts and metrics, the frequency score,
                         learned policies, the scale transfer (``irs-eval``,
                         ``irs-scale-transfer``)
:mod:`train.report`      the benchmark report: tables, figures, Markdown and HTML
:mod:`train.sweep`       the benchmark grid as independent cells on Ray (``irs-sweep``)
:mod:`train.bench`       the benchmark: train, evaluate, report (``irs-bench``)
:mod:`train.commands`    the console programs, one module each
=======================  ====================================================================

Data folders: ``train/hyperparams/<algo>.yml`` (rl-baselines3-zoo format) and
``train/sweep/specs/*.yml`` (sweep specs).
"""
