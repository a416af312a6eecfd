"""The benchmark grid as independent cells, on Ray or in this process (the job of ``irs-sweep``).

=================================  ==========================================================
:mod:`~train.sweep.run`            :func:`~train.sweep.run.run_sweep`: a sweep to completion,
                                   and its report
:mod:`~train.sweep.spec`           the sweep spec (YAML) and its quick edits
:mod:`~train.sweep.load`           reading and validating a spec
:mod:`~train.sweep.cells`          the cells, and what one cell does where it runs
:mod:`~train.sweep.schedule`       running the cells: dependencies, retries, progress
:mod:`~train.sweep.backends`       where the cells run: Ray tasks or this process
:mod:`~train.sweep.store`          the output folder: one atomic record per cell
:mod:`~train.sweep.report`         ``cells.csv``, the tables, ``bench.json``, the report
=================================  ==========================================================
"""
