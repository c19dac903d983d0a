"""Keep freed memory in the process instead of handing it back to the system at once.

flexdyn's runs allocate and free the same large arrays over and over: a KED self-check level of
the forging study's tau = 200 s lift writes four 12001 x 57 outputs (5.5 MB each), every level
stacks the instants' matrices (up to 33 MB). glibc serves blocks above its mmap threshold with
a fresh mapping and unmaps them when freed, and trims the heap's free top back to the system;
each new block then faults its pages in again, zeroed by the kernel. On the forging study (one
process, warm) that was 57-79 thousand page faults and 0.66-0.94 s of system time per pass, 7-9 %
of it; with the thresholds below, ~0 faults and 0.01-0.15 s (benchmarks/forging_study.py,
docs/performance.md). The arithmetic is untouched: the same numbers bit for bit.

`keep_freed_memory` raises glibc's mmap threshold to 32 MB (the largest it takes on 64-bit
systems) and its trim threshold to 256 MB, so a process holds up to that much freed memory for
its next run. The command line and the study pool's workers call it (processes flexdyn owns); a
library user may call it in their own. Elsewhere than glibc (macOS, Windows, musl) it does
nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

__all__ = ["keep_freed_memory", "MMAP_THRESHOLD_BYTES", "TRIM_THRESHOLD_BYTES"]

#: blocks up to this size come from the heap, not from a mapping of their own
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
#: free memory at the top of the heap kept for reuse before it is returned to the system
TRIM_THRESHOLD_BYTES = 256 * 1024 * 1024
_M_TRIM_THRESHOLD = -1  # glibc's mallopt parameters (malloc.h)
_M_MMAP_THRESHOLD = -3

_done = False


def keep_freed_memory() -> bool:
    """Set glibc's thresholds once for this process (see the module docstring); True where they
    were set, False where this is not glibc or it refused them."""
    global _done
    if _done:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    _done = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
    return _done
