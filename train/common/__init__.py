"""What every job of :mod:`train` shares: command-line plumbing, file writers, versions.

===========================  =========================================================
:mod:`train.common.cli`      one-line errors and exit status 2, status lines
:mod:`train.common.files`    YAML/JSON writers of plain values, atomic writes
:mod:`train.common.versions` software versions and the git commit of a result
===========================  =========================================================
"""
