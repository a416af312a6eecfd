"""The console programs, one module each: argument parsing and ``main(argv) -> exit status``.

======================  =====================================  ===========================
program                 module                                 the work it calls
======================  =====================================  ===========================
``irs-train``           :mod:`train.commands.train`            :mod:`train.training`
``irs-eval``            :mod:`train.commands.evaluate`         :mod:`train.evaluation`
``irs-bench``           :mod:`train.commands.bench`            :mod:`train.bench`
``irs-sweep``           :mod:`train.commands.sweep`            :mod:`train.sweep`
``irs-scale-transfer``  :mod:`train.commands.scale_transfer`   :mod:`train.evaluation`
======================  =====================================  ===========================

Each runs as ``python -m train.commands.<name>`` too. Bad arguments end the
program with exit status 2 and one line on stderr (:func:`train.common.cli.run_cli`).
"""
