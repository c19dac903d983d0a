"""`signals_held` defers SIGINT and SIGTERM to the end of its block, also when the process has
other threads: the kernel gives a process-directed signal to a thread that does not block it
(BLAS's pool, here a sleeping thread), and Python would otherwise run the handler in the main
thread inside the block (what left a `.out.partial-*` folder behind, a folder made but not yet
recorded for clean-up)."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from flexdyn.io import signals_held


class _Caught(Exception):
    pass


def _raise(signum: int, frame: object) -> None:
    raise _Caught(signum)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_on_another_thread_waits_for_the_block(signum: int) -> None:
    previous = signal.signal(signum, _raise)
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)  # does not block the signal
    other.start()
    inside = []
    try:
        with pytest.raises(_Caught):
            with signals_held():
                os.kill(os.getpid(), signum)
                for _ in range(200):  # many bytecodes and a sleep: room for a handler to run
                    time.sleep(0.0005)
                inside.append("done")
        assert inside == ["done"]  # the block ran to its end, the signal came after it
        assert signal.getsignal(signum) is _raise  # the handler is back
    finally:
        stop.set()
        other.join()
        signal.signal(signum, previous)


def test_a_block_without_signals_changes_nothing() -> None:
    previous = signal.getsignal(signal.SIGTERM)
    with signals_held():
        pass
    assert signal.getsignal(signal.SIGTERM) is previous
