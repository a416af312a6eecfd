"""The benchmark: train, evaluate beside the scripted baselines, report (the job of ``irs-bench``).

=============================  ================================================================
:mod:`~train.bench.config`     :class:`BenchConfig`, the quick and the full presets
:mod:`~train.bench.run`        :func:`run_bench`; ``--full`` runs on :mod:`train.sweep`
=============================  ================================================================
"""
