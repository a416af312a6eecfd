"""The benchmark: train, evaluate beside the scripted baselines, report (the job of ``irs-bench``).

=============================  ================================================================
:mod:`~train.bench.config`     :class:`~train.bench.config.BenchConfig`, the quick and the
                               full presets
:mod:`~train.bench.run`        :func:`~train.bench.run.run_bench`; ``--full`` runs on
                               :mod:`train.sweep`
=============================  ================================================================
"""
