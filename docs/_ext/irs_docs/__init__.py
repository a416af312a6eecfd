"""Helpers of the irs-gym documentation build.

:mod:`irs_docs.sphinx_ext` is the Sphinx extension (``conf.py`` loads it); the
other modules write pages and tables from the code and import nothing from
Sphinx, so that the tests can use them without it.
"""
