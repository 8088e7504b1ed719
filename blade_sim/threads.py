"""Thread counts of child processes (pure): worker processes get one BLAS (and numba) thread,
so that the cores go to the workers and not to threads that fight over them."""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

__all__ = ["BLAS_THREAD_VARIABLES", "ALL_THREAD_VARIABLES", "one_thread_in_children"]

BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
ALL_THREAD_VARIABLES = (*BLAS_THREAD_VARIABLES, "NUMBA_NUM_THREADS")


@contextmanager
def one_thread_in_children(names: Sequence[str] = BLAS_THREAD_VARIABLES) -> Iterator[None]:
    """Set ``names`` to 1 in this process's environment while child processes are started
    inside the block (they inherit it), then restore them."""
    saved = {k: os.environ.get(k) for k in names}
    os.environ.update({k: "1" for k in names})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
