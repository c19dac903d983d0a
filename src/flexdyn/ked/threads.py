"""Run small dense linear algebra on one BLAS thread.

KED solves thousands of small (tens to a few hundred DOF) eigenproblems and factorisations.
For such sizes a multi-threaded OpenBLAS spends more time synchronising its threads than
computing: on the 2-core test machine under load, one 99-DOF ``scipy.linalg.eigh`` took 4 ms
on one thread and 340 ms on two. `single_blas_thread` limits every OpenBLAS library loaded in
the process (numpy's and scipy's wheels each bundle one) to one thread for the duration of a
``with`` block and restores the previous counts afterwards. Without OpenBLAS (or if its
symbols are not found) it does nothing.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["single_blas_thread"]

_SUFFIXES = ("64_", "_64_", "", "_")
_CACHE: list[tuple[object, object]] | None = None


def _controls() -> list[tuple[object, object]]:
    """(get, set) function pairs of each loaded OpenBLAS."""
    global _CACHE
    if _CACHE is not None:
        return _CACHE
    found: list[tuple[object, object]] = []
    paths: list[str] = []
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            for line in maps:
                path = line.split()[-1] if line.strip() else ""
                name = path.rsplit("/", 1)[-1]
                if "openblas" in name and ".so" in name and path not in paths:
                    paths.append(path)
    except OSError:
        paths = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in ("scipy_openblas", "openblas"):
            pair = None
            for suffix in _SUFFIXES:
                get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                set_ = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and set_ is not None:
                    get.restype = ctypes.c_int
                    set_.argtypes = [ctypes.c_int]
                    pair = (get, set_)
                    break
            if pair is not None:
                found.append(pair)
                break
    _CACHE = found
    return found


@contextmanager
def single_blas_thread(enabled: bool = True) -> Iterator[None]:
    """Limit OpenBLAS to one thread inside the block (no-op if ``enabled`` is false)."""
    if not enabled:
        yield
        return
    controls = _controls()
    previous = []
    for get, set_ in controls:
        previous.append(int(get()))  # type: ignore[operator]
        set_(1)  # type: ignore[operator]
    try:
        yield
    finally:
        for (_, set_), count in zip(controls, previous):
            set_(count)  # type: ignore[operator]
