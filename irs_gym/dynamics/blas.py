"""One BLAS thread for the small matrix computations of the dynamics.

The dynamics build their maps from many tiny matrices (8 x 8 matrix
exponentials). OpenBLAS parallelizes each call over every core by default;
on tiny matrices its threads only wait for each other, and with another
process busy on the machine a batch of matrix exponentials runs many times
slower than on one thread. :func:`single_threaded` limits BLAS
to one thread for the length of a block, through threadpoolctl, without
touching the rest of the process or asking users to set
``OPENBLAS_NUM_THREADS``.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator

from threadpoolctl import ThreadpoolController

__all__ = ["single_threaded"]


@functools.cache
def _controller() -> ThreadpoolController:
    # Scanning the loaded libraries costs milliseconds: once per process.
    return ThreadpoolController()


@contextlib.contextmanager
def single_threaded() -> Iterator[None]:
    """Run the block with one BLAS thread (the previous limits come back after it)."""
    with _controller().limit(limits=1, user_api="blas"):
        yield
