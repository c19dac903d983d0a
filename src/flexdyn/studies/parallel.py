"""Run a study's independent pieces of work on worker processes, the longest first.

A study hands `run_work` a list of `Work` (a module-level function, its arguments, a name for
messages and an expected cost); the results come back in the list's order, as if the list had run
in a plain loop. With one worker the loop runs here, in this process; with more, on a pool of
forked processes (decisions.md, "The forging study on two cores": fork starts a worker in ~4 ms,
spawn or forkserver re-import flexdyn in ~0.7-1 s each, and threads serialise on the GIL).

What the pool guarantees:

* the same numbers as the loop: every piece runs with BLAS on one thread, here and in the
  workers, so no reduction is split differently;
* a worker's exception is raised here as itself (type and message; its traceback as a note);
  a worker that dies is a `WorkerDied` naming the work it was running;
* each warning a worker records is re-issued here once, through this process's filters;
* Ctrl-C and SIGTERM reach only this process (workers ignore SIGINT, which a terminal sends to the
  whole process group) and end every worker before they propagate; a worker whose parent dies
  is killed by the kernel (Linux), so none is left behind.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import pickle
import signal
import sys
import traceback
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any, Generic, NoReturn, TypeVar

import numpy as np

from flexdyn.allocator import keep_freed_memory
from flexdyn.errors import FlexdynError
from flexdyn.io import signals_held
from flexdyn.ked.threads import single_blas_thread

T = TypeVar("T")

__all__ = ["Work", "WorkerDied", "WorkerPool", "run_work", "usable_cores", "worker_pool"]

#: seconds a worker gets to exit after SIGTERM before it is killed
_EXIT_GRACE_S = 1.0


class WorkerDied(FlexdynError):
    """A worker process ended (killed, out of memory, crashed) before finishing its work."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Work(Generic[T]):
    """One independent piece of a study.

    Parameters
    ----------
    name
        What the piece is, for messages (``"lifting_tau20"``).
    fn
        A module-level function (workers receive it by reference), called as ``fn(*args)``.
    args
        Its arguments; they, and what ``fn`` returns, must pickle.
    cost
        Expected duration, s: the pool starts the costliest pieces first, so that the short ones
        fill in at the end. Only the order matters.
    """

    name: str
    fn: Callable[..., T]
    args: tuple[Any, ...] = ()
    cost: float = 1.0


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity, where the system tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def _resolve_workers(workers: int | None, n_work: int) -> int:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers: must be a whole number >= 1 (1 runs everything in this process), got {workers!r}")
    if multiprocessing.current_process().daemon:
        return 1  # a daemonic process (one of our workers, a dask worker) may not start processes
    if workers is None:
        return max(1, min(usable_cores(), n_work))
    return min(workers, max(n_work, 1))


# ---- the worker's side --------------------------------------------------------------------------


def _die_with_parent(parent_pid: int) -> None:
    """Ask the kernel to kill this process when its parent ends (Linux; elsewhere a no-op)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent_pid:  # the parent ended before the request was in place
        os._exit(1)


def _portable_error(exc: BaseException) -> tuple[BaseException, str]:
    """The exception as it can cross to the parent (itself if it pickles back to an equal message),
    with its formatted traceback."""
    text = "".join(traceback.format_exception(exc))
    try:
        back = pickle.loads(pickle.dumps(exc))
        if type(back) is type(exc) and str(back) == str(exc):
            return exc, text
    except Exception:  # noqa: BLE001 - any pickling failure falls back to the message
        pass
    return RuntimeError(f"{type(exc).__name__}: {exc}"), text


def _recorded(caught: list[warnings.WarningMessage]) -> list[tuple[Warning, type[Warning], str, int]]:
    out = []
    for w in caught:
        message = w.message if isinstance(w.message, Warning) else w.category(str(w.message))
        try:
            pickle.dumps(message)
        except Exception:  # noqa: BLE001 - an unpicklable warning goes as its text
            message = w.category(str(message))
        out.append((message, w.category, w.filename, w.lineno))
    return out


def _worker_loop(conn: Connection, parent_pid: int) -> None:
    """Serve pieces of work from ``conn`` until told to stop (``None``) or the parent goes away."""
    # started with SIGINT and SIGTERM held (`WorkerPool`): set their dispositions, then let them in
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and ends us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # terminate at once, whatever handler was inherited
    _die_with_parent(parent_pid)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    keep_freed_memory()  # a worker's pieces allocate the same large arrays again and again
    with single_blas_thread():
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                return
            if message is None:
                return
            index, fn, args = message
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")  # record each one; the parent's filters decide
                try:
                    reply: tuple[Any, ...] = (index, True, fn(*args))
                except Exception as exc:  # noqa: BLE001 - every failure goes back to the parent
                    reply = (index, False, _portable_error(exc))
            try:
                _send_reply(conn, (*reply, _recorded(caught)))
            except Exception as exc:  # noqa: BLE001 - e.g. a result that does not pickle
                _send_reply(conn, (index, False, _portable_error(exc), _recorded(caught)))


# ---- the results' way back -----------------------------------------------------------------------
# A study's results are arrays (187 MB for the forging study): pickled with protocol 5, each
# array's memory goes through the pipe as it is (out of band) and arrives in memory that becomes
# the new array, one copy instead of the three of an in-band pickle (into the pickle, out of the
# pipe into a message, out of the message into the array).


def _send_reply(conn: Connection, reply: tuple[Any, ...]) -> None:
    buffers: list[pickle.PickleBuffer] = []
    head = pickle.dumps(reply, protocol=5, buffer_callback=buffers.append)
    raw = [b.raw() for b in buffers]
    conn.send((head, [m.nbytes for m in raw]))
    for m in raw:
        conn.send_bytes(m)


def _receive_reply(conn: Connection) -> Any:
    head, sizes = conn.recv()
    buffers = []
    for n in sizes:
        buffer = np.empty(n, dtype=np.uint8)
        if n:
            conn.recv_bytes_into(buffer)
        else:
            conn.recv_bytes()
        buffers.append(buffer)
    return pickle.loads(head, buffers=buffers)


# ---- the parent's side --------------------------------------------------------------------------


def _reissue(recorded: list[tuple[Warning, type[Warning], str, int]]) -> None:
    """Issue a worker's warnings here, each once, as if raised where the worker raised them (the
    module's registry keeps the loop's "once per place" filtering)."""
    for message, category, filename, lineno in recorded:
        module = next((m for m in list(sys.modules.values()) if getattr(m, "__file__", None) == filename), None)
        registry = module.__dict__.setdefault("__warningregistry__", {}) if module is not None else None
        warnings.warn_explicit(message, category, filename, lineno, registry=registry)


def _start_method() -> str:
    # fork where it is safe with the numerical libraries' threads (Linux); macOS's frameworks
    # and Windows need a fresh interpreter per worker (~1 s each to import flexdyn)
    return "fork" if sys.platform.startswith("linux") else "spawn"


def _death_cause(exitcode: int | None) -> str:
    if exitcode is None:
        return "ended"
    if exitcode < 0:
        try:
            return f"was killed by signal {-exitcode} ({signal.Signals(-exitcode).name})"
        except ValueError:
            return f"was killed by signal {-exitcode}"
    return f"exited with code {exitcode}"


@dataclass(slots=True)
class _Worker:
    process: Any  # multiprocessing.Process of the chosen context
    conn: Connection
    running: int | None = None  # index of the work it runs


@dataclass(slots=True)
class WorkerPool:
    """``workers`` processes, started at once (``with WorkerPool(2) as pool: pool.run(work)``).

    Start the pool before any thread of your own (a progress bar's monitor, say): a forked
    process keeps only the thread that forked it. ``workers`` = 1 starts nothing and runs the
    work in this process.
    """

    workers: int
    _pool: list[_Worker] = field(default_factory=list)

    def __enter__(self) -> WorkerPool:
        if self.workers > 1:
            ctx: Any = multiprocessing.get_context(_start_method())
            with warnings.catch_warnings():
                # Python >= 3.12 warns on fork with other threads alive; ours are OpenBLAS's idle
                # pool, which re-initialises in the child (pthread_atfork)
                warnings.filterwarnings("ignore", message=".*use of fork\\(\\) may lead to deadlocks", category=DeprecationWarning)
                # the objects alive now go to the collector's permanent generation until the
                # workers are started: a worker's collections then never write to (and so copy)
                # the pages it shares with this process (~10 000 page faults fewer in the forging
                # study's two workers, docs/decisions.md)
                gc.freeze()
                try:
                    for _ in range(self.workers):
                        ours, theirs = ctx.Pipe()
                        with signals_held():  # the worker sets its dispositions before it takes one
                            process = ctx.Process(target=_worker_loop, args=(theirs, os.getpid()), daemon=True,
                                                  name="flexdyn-worker")
                            process.start()
                        theirs.close()
                        self._pool.append(_Worker(process, ours))
                except BaseException:
                    self.close()
                    raise
                finally:
                    gc.unfreeze()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *_: object) -> None:
        self.close(graceful=exc_type is None)

    def close(self, *, graceful: bool = False) -> None:
        """End every worker and wait for them: told to stop when ``graceful`` (all idle, after a
        finished `run`), else terminated at once (a failure, Ctrl-C, SIGTERM)."""
        for w in self._pool:
            if not w.process.is_alive():
                continue
            if graceful and w.running is None:
                try:
                    w.conn.send(None)
                    continue
                except OSError:
                    pass
            w.process.terminate()
        for w in self._pool:
            w.process.join(_EXIT_GRACE_S)
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
            w.conn.close()
        self._pool.clear()

    def run(self, work: Sequence[Work[T]], *, on_done: Callable[[str], object] | None = None) -> list[T]:
        """Run every piece; return their results in the order of ``work``.

        ``on_done(name)`` is called here as each piece finishes. The first failure stops the
        rest: the exception is raised here (the pool must then be closed, as ``with`` does).
        """
        if not self._pool:
            return _run_here(work, on_done)
        order = sorted(range(len(work)), key=lambda i: -work[i].cost)  # stable: ties keep their order
        results: dict[int, T] = {}
        for w in self._pool:
            self._hand_out(w, work, order)
        while any(w.running is not None for w in self._pool):
            busy = [w for w in self._pool if w.running is not None]
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
            for w in busy:
                if w.conn in ready or w.conn.poll():
                    index, ok, payload, recorded = self._receive(w, work)
                    w.running = None
                    _reissue(recorded)
                    if not ok:
                        _raise_from_worker(payload, work[index].name)
                    results[index] = payload
                    if on_done is not None:
                        on_done(work[index].name)
                    self._hand_out(w, work, order)
                elif w.process.sentinel in ready:
                    self._died(w, work)
        return [results[i] for i in range(len(work))]

    @staticmethod
    def _hand_out(w: _Worker, work: Sequence[Work[Any]], order: list[int]) -> None:
        if order:
            index = order.pop(0)
            w.conn.send((index, work[index].fn, work[index].args))
            w.running = index

    def _receive(self, w: _Worker, work: Sequence[Work[Any]]) -> tuple[int, bool, Any, Any]:
        try:
            reply: tuple[int, bool, Any, Any] = _receive_reply(w.conn)
        except (EOFError, OSError):
            self._died(w, work)
        return reply

    @staticmethod
    def _died(w: _Worker, work: Sequence[Work[Any]]) -> NoReturn:
        name = work[w.running].name if w.running is not None else "?"
        w.running = None
        # its pipes close a moment before the kernel can report how it ended
        w.process.join(_EXIT_GRACE_S)
        raise WorkerDied(f"the worker process (pid {w.process.pid}) running '{name}' {_death_cause(w.process.exitcode)} "
                         "before it finished; the run stopped and wrote nothing")


def _raise_from_worker(payload: tuple[BaseException, str], name: str) -> NoReturn:
    exc, text = payload
    exc.add_note(f"raised in a worker process while running '{name}'; its traceback:\n{text}")
    raise exc


def _run_here(work: Sequence[Work[T]], on_done: Callable[[str], object] | None) -> list[T]:
    out = []
    with single_blas_thread():  # as in the workers: the same numbers either way
        for piece in work:
            out.append(piece.fn(*piece.args))
            if on_done is not None:
                on_done(piece.name)
    return out


@contextmanager
def worker_pool(workers: int | None, n_work: int) -> Iterator[WorkerPool]:
    """A started `WorkerPool` of ``workers`` processes (``None``: one per usable core, at most one
    per piece; in a daemonic process, such as a worker of this pool or of dask, always 1: those
    may not start processes of their own)."""
    with WorkerPool(_resolve_workers(workers, n_work)) as pool:
        yield pool


def run_work(work: Sequence[Work[T]], *, workers: int | None = None,
             on_done: Callable[[str], object] | None = None) -> list[T]:
    """Run the pieces of ``work`` on ``workers`` processes and return their results in order."""
    with worker_pool(workers, len(work)) as pool:
        return pool.run(work, on_done=on_done)
