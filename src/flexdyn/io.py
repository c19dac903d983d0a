"""Atomic output: a failed run never leaves half a result that looks whole.

Single files are written to a temporary sibling and renamed over the target (``os.replace`` is
atomic on POSIX). A study's output directory is filled in a temporary sibling directory and
swapped in only when everything was written; the previous results stay until then.

An output directory is replaced whole, so flexdyn only ever replaces a folder it owns: one it wrote
itself (it holds the marker file `OUTPUT_MARKER`) or an empty one. It refuses the working
directory and its parents, a folder holding the model file, a folder of someone else's files, and
anything that is not a folder (a regular file, a device), before any work is done.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.errors import OutputError

OUTPUT_MARKER = ".flexdyn-output"
"""Name of the file that marks a folder as written by flexdyn (and so safe to replace)."""


def _umask() -> int:
    current = os.umask(0o022)
    os.umask(current)
    return current


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path.

    The file gets the permissions the user's umask gives a new file (``mkstemp`` alone would
    make it 0600, unreadable to colleagues on a shared drive).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if np.isfinite(f) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def atomic_write_json(path: str | os.PathLike[str], payload: Any) -> Path:
    """Write ``payload`` as indented JSON (numpy values converted, NaN as null)."""
    return atomic_write_text(path, json.dumps(_jsonable(payload), indent=2) + "\n")


def atomic_write_csv(
    path: str | os.PathLike[str], header: Sequence[str], columns: Sequence[np.ndarray], *, fmt: str = "%.9g"
) -> Path:
    """Write equal-length columns as a CSV table with a header row."""
    if len(header) != len(columns):
        raise ValueError(f"{len(header)} column names for {len(columns)} columns")
    n = {len(c) for c in columns}
    if len(n) > 1:
        raise ValueError(f"columns of unequal length {sorted(n)}")
    import io as _io

    buffer = _io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    data = np.column_stack([np.asarray(c, dtype=float) for c in columns]) if columns else np.empty((0, 0))
    for row in data:
        writer.writerow([fmt % v for v in row])
    return atomic_write_text(path, buffer.getvalue())


def check_output_dir(path: str | os.PathLike[str], *, protect: Sequence[str | os.PathLike[str]] = ()) -> Path:
    """Return the resolved output folder, or raise `OutputError` if flexdyn may not replace it.

    ``protect`` lists files (the model file) that must never lie inside the folder.
    """
    given = Path(path)
    target = given.resolve()
    if os.path.lexists(given) and not given.is_dir():
        kind = "a regular file" if given.is_file() else "not a folder (a device, pipe or socket)"
        raise OutputError(f"--out {given}: is {kind}; flexdyn writes its results into a folder of "
                          "its own and never replaces other files: give a folder name")
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents:
        raise OutputError(f"--out {given}: is the working directory{'' if target == cwd else ' or one of its parents'}; "
                          "flexdyn replaces its output folder whole, so give a new folder, e.g. --out out/run1")
    home = Path.home().resolve()
    if target == home or target in home.parents:
        raise OutputError(f"--out {given}: is your home folder or one of its parents; give a new folder")
    for item in protect:
        kept = Path(item).resolve()
        if target == kept or target in kept.parents:
            raise OutputError(f"--out {given}: holds the model file {item}; flexdyn replaces its output "
                              "folder whole, so give a folder of its own, e.g. --out out/run1")
    if target.is_dir():
        if not (target / OUTPUT_MARKER).is_file():
            try:
                with os.scandir(target) as listing:
                    first = next(listing, None)
            except OSError as exc:
                raise OutputError(f"--out {given}: cannot be read ({exc.strerror})") from None
            if first is not None:
                raise OutputError(
                    f"--out {given}: holds files flexdyn did not write (no {OUTPUT_MARKER} marker); "
                    "flexdyn replaces its output folder whole and never deletes other files: "
                    "give a new or empty folder")
    parent = target.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"--out {given}: {parent} is a file, so no folder can be made below it")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"--out {given}: the folder {parent} is not writable")
    return target


_LIVE_PARTIALS: set[Path] = set()
"""Temporary output folders not yet swapped in or removed (see `remove_partial_outputs`)."""


def remove_partial_outputs() -> None:
    """Remove every temporary output folder still alive.

    The CLI calls this when Ctrl-C or SIGTERM ends a run: the signal can arrive inside the
    context manager's own exit machinery, before its generator sees the exception, and the
    generator's clean-up would then wait for garbage collection (which may never come at exit).
    """
    for work in list(_LIVE_PARTIALS):
        shutil.rmtree(work, ignore_errors=True)
        _LIVE_PARTIALS.discard(work)


_HELD = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM for the block: they are delivered (and raise) when it ends.

    Blocking them in this thread is not enough: the kernel gives a process's signal to any
    thread that does not block it (BLAS's pool), and Python then runs its handler in the main
    thread at once, inside the block. So for the block the Python handlers only note the
    signal; the previous handlers take it when the block ends. Only the main thread receives
    Python signal handlers, so elsewhere this is a no-op.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []

    def note(signum: int, frame: object) -> None:
        noted.append(signum)

    previous = {}
    for signum in _HELD:
        handler = signal.getsignal(signum)
        if handler is not None:  # None: installed outside Python, left alone
            previous[signum] = signal.signal(signum, note)
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, set(_HELD))
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a signal blocked here is noted now
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for number in dict.fromkeys(noted):
            signal.raise_signal(number)  # to the handler it was meant for


@contextmanager
def atomic_output_dir(
    path: str | os.PathLike[str], *, protect: Sequence[str | os.PathLike[str]] = ()
) -> Iterator[Path]:
    """Yield a fresh temporary directory that replaces ``path`` only if the block succeeds.

    ``path`` must pass `check_output_dir` (checked again here, just before anything is moved).
    On an exception (Ctrl-C and SIGTERM included) the temporary directory is removed and any
    previous ``path`` is untouched. The two steps where an interrupt could leave debris, making
    the temporary folder and swapping it in, hold the signals until they are done.
    """
    target = check_output_dir(path, protect=protect)
    target.parent.mkdir(parents=True, exist_ok=True)
    work: Path | None = None
    try:
        with signals_held():  # the folder exists only once `work` names it
            work = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
            _LIVE_PARTIALS.add(work)
        os.chmod(work, 0o777 & ~_umask())  # as a folder made by mkdir, not mkdtemp's 0700
        (work / OUTPUT_MARKER).write_text("written by flexdyn; this folder is replaced whole by the next run\n")
        yield work
        check_output_dir(path, protect=protect)
    except BaseException:
        if work is not None:
            shutil.rmtree(work, ignore_errors=True)
            _LIVE_PARTIALS.discard(work)
        raise
    with signals_held():  # between the renames neither the old nor the new results are in place
        old = None
        if target.exists():
            old = target.parent / f".{target.name}.old-{os.getpid()}"
            if old.exists():
                shutil.rmtree(old)
            os.replace(target, old)
        os.replace(work, target)
        _LIVE_PARTIALS.discard(work)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
