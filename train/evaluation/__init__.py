"""Evaluating controllers on the IRS protocol (the job of ``irs-eval`` and ``irs-scale-transfer``).

==========================================  ================================================
:mod:`~train.evaluation.protocol`           the maneuvers, plant conditions, speed grid
:mod:`~train.evaluation.policies`           baselines by name and runs by folder
:mod:`~train.evaluation.learned`            a trained run as a policy
:mod:`~train.evaluation.rollout`            one episode per env, and its metrics
:mod:`~train.evaluation.frequency`          the closed-loop frequency score
:mod:`~train.evaluation.grid`               the evaluation grid:
                                            :func:`~train.evaluation.grid.evaluate_grid`
:mod:`~train.evaluation.results`            the output folder (``metrics.csv`` ...)
:mod:`~train.evaluation.twin`               the full-size twin env in normalized time
:mod:`~train.evaluation.scale_transfer`     policies on the twins: what carries over
==========================================  ================================================
"""
