"""The benchmark report of an ``irs-eval`` output folder: ``report.md`` and ``report.html``.

=====================================  =====================================================
:mod:`~train.report.build`             :func:`~train.report.build.build_report`: reads the
                                       tables, writes the report and its figures
:mod:`~train.report.tables`            reading results, means with 95 % intervals, formats
:mod:`~train.report.figures`           the figures (traces, NRMSE, frequency, Bode)
:mod:`~train.report.document`          the report as blocks: Markdown and HTML
:mod:`~train.report.scale_transfer`    the scale-transfer tables and section
=====================================  =====================================================
"""
