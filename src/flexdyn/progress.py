"""Progress bars for long runs (tqdm on stderr, hidden when stderr is not a terminal)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def progress_bar(total: int, desc: str, *, unit: str = "step", enabled: bool = True) -> Iterator[Callable[[], object]]:
    """Yield a function to call once per unit of work; it draws a bar when ``enabled``."""
    if not enabled:
        yield lambda: None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit=unit, leave=False, disable=None)
    try:
        yield bar.update
    finally:
        bar.close()
