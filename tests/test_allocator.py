"""`flexdyn.allocator.keep_freed_memory`: freed large arrays are reused, not faulted in again.

Each case runs in a fresh interpreter (the setting is per process). Each round allocates and fills
three 16 MB arrays, then frees them, as a KED level's outputs come and go; the minor page faults
of the last thirty of forty rounds are counted. glibc's default lifts its mmap threshold to 16 MB
after the first round (its dynamic rule) but trims the heap's free top above twice that, so the
freed blocks partly go back to the system and are faulted in again (measured: 45 750 faults over
the thirty rounds, ~1500 pages a round); with the thresholds set they stay in the heap (0). The
bounds: the default above 1024 pages (4 MB) a round, the kept below 64 pages a round (room for the
interpreter's own small allocations).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

PROBE = """
import json, resource, sys
import numpy as np
from flexdyn.allocator import keep_freed_memory
done = keep_freed_memory() if sys.argv[1] == "on" else False
for k in range(40):
    if k == 10:
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    blocks = [np.empty(2 * 1024 * 1024) for _ in range(3)]  # 16 MB each
    for b in blocks:
        b.fill(1.0)
    del blocks, b
print(json.dumps({"set": done, "faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before}))
"""

ROUNDS = 30


def _probe(mode: str) -> dict[str, object]:
    out = subprocess.run([sys.executable, "-c", PROBE, mode], check=True, capture_output=True, text=True)
    return dict(json.loads(out.stdout))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt: Linux only (a no-op elsewhere)")
def test_freed_arrays_are_reused_instead_of_faulted_in_again() -> None:
    default, kept = _probe("off"), _probe("on")
    assert kept["set"] is True
    assert int(default["faults"]) > ROUNDS * 1024  # the default gives the blocks back and faults them in again
    assert int(kept["faults"]) < ROUNDS * 64


def test_setting_twice_is_harmless() -> None:
    from flexdyn.allocator import keep_freed_memory

    first = keep_freed_memory()
    assert keep_freed_memory() is first
