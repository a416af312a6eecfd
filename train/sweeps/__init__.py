"""Shipped sweep specs of ``irs-sweep`` (YAML files; see :mod:`train.sweep.spec`)."""
