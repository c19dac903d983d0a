"""Run small dense linear algebra on one BLAS thread.

KED solves thousands of small (tens to a few hundred DOF) eigenproblems and factorisations.
For such sizes a multi-threaded OpenBLAS spends more time synchronising its threads than
computing: on the 2-core test machine under load, one 99-DOF ``scipy.linalg.eigh`` took 4 ms
on one thread and 340 ms on two. `single_blas_thread` limits the BLAS libraries loaded in the
process to one thread for the duration of a ``with`` block (threadpoolctl) and restores them
afterwards.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from threadpoolctl import threadpool_limits

__all__ = ["single_blas_thread"]


@contextmanager
def single_blas_thread(enabled: bool = True) -> Iterator[None]:
    """Limit BLAS to one thread inside the block (no-op when ``enabled`` is false)."""
    if not enabled:
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield
