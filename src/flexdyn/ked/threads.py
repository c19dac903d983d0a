"""Run small dense linear algebra on one BLAS thread.

KED solves thousands of small (tens to a few hundred DOF) eigenproblems and factorisations.
For such sizes a multi-threaded OpenBLAS spends more time synchronising its threads than
computing: on the 2-core test machine under load, one 99-DOF ``scipy.linalg.eigh`` took 4 ms
on one thread and 340 ms on two. `single_blas_thread` limits the BLAS libraries loaded in the
process to one thread for the duration of a ``with`` block (threadpoolctl) and restores them
afterwards.

Entering a limit is not free: ``threadpool_limits`` scans the loaded libraries each time
(~2.4 ms; the forging study entered 179 blocks, 0.43 s of its profile). A block nested in one
that already holds the limit, in the same thread, is therefore a no-op, and the outermost block
reuses one `ThreadpoolController`, scanned again only when modules were imported since (a new
BLAS library is only loaded by an import, so the count of ``sys.modules`` is a cheap proxy).
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from threadpoolctl import ThreadpoolController

__all__ = ["single_blas_thread"]

_held = threading.local()
_controller: tuple[int, ThreadpoolController] | None = None


def _blas_controller() -> ThreadpoolController:
    global _controller
    if _controller is None or _controller[0] != len(sys.modules):
        _controller = (len(sys.modules), ThreadpoolController())
    return _controller[1]


@contextmanager
def single_blas_thread(enabled: bool = True) -> Iterator[None]:
    """Limit BLAS to one thread inside the block (no-op when ``enabled`` is false or an outer
    block of this thread already holds the limit)."""
    if not enabled or getattr(_held, "depth", 0) > 0:
        yield
        return
    _held.depth = 1
    try:
        with _blas_controller().limit(limits=1, user_api="blas"):
            yield
    finally:
        _held.depth = 0
