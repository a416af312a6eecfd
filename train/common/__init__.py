"""What every job of :mod:`train` shares: command-line plumbing, files, locks, versions.

=============================  =========================================================
:mod:`train.common.cli`        one-line errors and exit status 2, status lines
:mod:`train.common.files`      YAML/JSON writers of plain values, atomic writes
:mod:`train.common.lock`       one process at a time per folder (an OS file lock)
:mod:`train.common.versions`   software versions and the git commit of a result
=============================  =========================================================
"""
