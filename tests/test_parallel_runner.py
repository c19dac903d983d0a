"""The studies' worker pool (`flexdyn.studies.parallel`): results in order whatever the pool,
the longest work first, a worker's errors and warnings carried to the parent as they were raised,
and a worker that dies named, not waited for."""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
import warnings

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.studies.parallel import Work, WorkerDied, run_work


def square(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


def arrays() -> dict[str, object]:
    base = np.arange(24.0).reshape(4, 6)
    return {"c": base, "f": np.asfortranarray(base), "strided": base[:, ::2], "empty": np.zeros((0, 3)),
            "ints": np.arange(5, dtype=np.int32), "objects": np.array([None, "x"], dtype=object), "scalar": 1.5}


def timed_nap(seconds: float) -> tuple[float, float]:
    start = time.monotonic()  # CLOCK_MONOTONIC: one clock for every process of the machine
    time.sleep(seconds)
    return start, time.monotonic()


def bad_model(name: str) -> None:
    raise ModelError([f"part '{name}': length -1 m must be positive", "second problem"], source="model.toml")


class Unpicklable(Exception):
    def __init__(self, a: int, b: int) -> None:
        super().__init__(f"a={a}, b={b}")
        self.lock = threading.Lock()  # no pickler takes a lock (tblib's, which dask installs, neither)


def unpicklable_error() -> None:
    raise Unpicklable(1, 2)


def warn_twice_and_return(tag: str) -> str:
    for _ in range(2):  # the same place twice: the 'default' filter shows it once
        warnings.warn(f"self-check {tag}: estimate 3 % above 1 %", RuntimeWarning, stacklevel=1)
    warnings.warn(f"another warning of {tag}", UserWarning, stacklevel=1)
    return tag


def interrupted_nap() -> str:
    os.kill(os.getpid(), signal.SIGINT)  # what Ctrl-C sends to every process of the terminal's group
    time.sleep(0.2)
    return "finished"


def die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def test_results_come_back_in_order_from_several_processes() -> None:
    work = [Work(name=f"w{i}", fn=square, args=(i,), cost=float(i % 3)) for i in range(7)]
    done: list[str] = []
    results = run_work(work, workers=2, on_done=done.append)
    assert [r[0] for r in results] == [i * i for i in range(7)]
    assert len({pid for _, pid in results} - {os.getpid()}) == 2  # both workers ran some, none here
    assert sorted(done) == sorted(w.name for w in work)  # one progress call per piece
    assert multiprocessing.active_children() == []
    serial = run_work(work, workers=1)
    assert [r[0] for r in serial] == [r[0] for r in results] and {pid for _, pid in serial} == {os.getpid()}


def test_arrays_come_back_equal_and_writable() -> None:
    # results cross the pipe out of band (pickle protocol 5): every layout must survive
    (back,) = run_work([Work(name="arrays", fn=arrays), Work(name="other", fn=square, args=(3,))], workers=2)[:1]
    here = arrays()
    for key, value in here.items():
        if isinstance(value, np.ndarray):
            got = back[key]
            assert got.dtype == value.dtype and got.shape == value.shape and np.array_equal(got, value), key
            assert got.flags.writeable and got.flags.f_contiguous == value.flags.f_contiguous, key
            got[...] = got  # writable in place
    assert back["scalar"] == 1.5


def test_longest_work_starts_first() -> None:
    # two workers, four naps: the two costliest are handed out first, the others only once one of
    # those has ended (each worker holds one piece at a time), so this holds on any machine load
    costs = [1.0, 4.0, 3.0, 2.0]
    results = run_work([Work(name=f"c{c:g}", fn=timed_nap, args=(0.2,), cost=c) for c in costs], workers=2)
    first_ends = min(results[1][1], results[2][1])
    assert results[3][0] >= first_ends and results[0][0] >= first_ends


def test_a_workers_error_is_raised_as_itself() -> None:
    with pytest.raises(ModelError) as info:
        run_work([Work(name="lifting_tau20", fn=bad_model, args=("boom",)), Work(name="other", fn=timed_nap, args=(0.5,))],
                 workers=2)
    assert info.value.problems == ("part 'boom': length -1 m must be positive", "second problem")
    assert info.value.source == "model.toml" and str(info.value).startswith("model.toml: 2 problems")
    assert any("lifting_tau20" in note and "bad_model" in note for note in info.value.__notes__)
    assert multiprocessing.active_children() == []


def test_an_error_that_does_not_pickle_keeps_its_message() -> None:
    with pytest.raises(RuntimeError, match="Unpicklable: a=1, b=2"):
        run_work([Work(name="x", fn=unpicklable_error), Work(name="y", fn=square, args=(2,))], workers=2)


@pytest.mark.parametrize("action", ["always", "default"])
def test_warnings_are_reissued_once_each_as_in_the_loop(action: str) -> None:
    work = [Work(name=t, fn=warn_twice_and_return, args=(t,)) for t in ("a", "b", "c")]
    seen = {}
    for workers in (1, 2):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter(action)
            assert run_work(work, workers=workers) == ["a", "b", "c"]
        seen[workers] = sorted((str(w.message), w.category.__name__, os.path.basename(w.filename), w.lineno) for w in caught)
    assert seen[1] == seen[2]
    assert len(seen[2]) == (9 if action == "always" else 6)
    assert all(name == os.path.basename(__file__) for _, _, name, _ in seen[2])


def test_a_worker_that_dies_is_named_not_waited_for() -> None:
    start = time.monotonic()
    with pytest.raises(WorkerDied, match=r"running 'leaning_middle' was killed by signal 9 \(SIGKILL\)"):
        run_work([Work(name="leaning_middle", fn=die), Work(name="long", fn=timed_nap, args=(30.0,))], workers=2)
    assert time.monotonic() - start < 10.0  # the 30 s nap of the other worker is terminated, not awaited
    assert multiprocessing.active_children() == []


def test_workers_leave_ctrl_c_to_the_parent() -> None:
    # the parent ends the workers itself; a worker taking SIGINT would die with a traceback
    assert run_work([Work(name="a", fn=interrupted_nap), Work(name="b", fn=interrupted_nap)], workers=2) == ["finished"] * 2


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_workers_must_be_a_positive_whole_number(workers: object) -> None:
    with pytest.raises(ValueError, match="workers: must be a whole number >= 1"):
        run_work([Work(name="x", fn=square, args=(1,))], workers=workers)  # type: ignore[arg-type]


@pytest.mark.parametrize(("argv", "message"), [
    (["study", "forging", "--workers", "0"], "argument --workers: must be a whole number >= 1, got 0"),
    (["study", "forging", "--workers", "two"], "argument --workers: must be a whole number >= 1, got 'two'"),
    (["study", "percussion", "--workers", "2"], "--workers: study 'percussion' runs in one process"),
])
def test_cli_refuses_bad_workers(tmp_path, capsys, argv: list[str], message: str) -> None:  # type: ignore[no-untyped-def]
    from flexdyn.cli.main import main

    try:
        code = main([*argv, "--out", str(tmp_path / "out")])
    except SystemExit as exc:  # argparse's own errors
        code = int(exc.code or 0)
    assert code == 2 and message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def nested_pool(n: int) -> list[tuple[int, int]]:
    # inside a worker (a daemonic process, which may not have children) the pool runs here
    return run_work([Work(name=f"inner{i}", fn=square, args=(i,)) for i in range(n)], workers=2)


def test_a_pool_inside_a_worker_runs_in_that_worker() -> None:
    for inner in run_work([Work(name=f"outer{k}", fn=nested_pool, args=(3,)) for k in range(2)], workers=2):
        assert [r[0] for r in inner] == [0, 1, 4] and len({pid for _, pid in inner}) == 1
        assert inner[0][1] != os.getpid()


def test_a_pool_started_from_another_thread() -> None:
    out: list[object] = []
    thread = threading.Thread(target=lambda: out.append(run_work([Work(name=f"t{i}", fn=square, args=(i,)) for i in range(4)],
                                                                 workers=2)))
    thread.start()
    thread.join(60)
    assert [r[0] for r in out[0]] == [0, 1, 4, 9]  # type: ignore[index]
    assert multiprocessing.active_children() == []


def test_the_spawn_start_method_gives_the_same_results(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # where fork is not used (macOS, Windows) each worker is a fresh interpreter
    from flexdyn.studies import parallel

    monkeypatch.setattr(parallel, "_start_method", lambda: "spawn")
    work = [Work(name=f"w{i}", fn=divmod, args=(17, i + 1)) for i in range(4)]
    assert run_work(work, workers=2) == [divmod(17, i + 1) for i in range(4)]
    with pytest.raises(ZeroDivisionError):
        run_work([Work(name="zero", fn=divmod, args=(1, 0)), Work(name="one", fn=divmod, args=(1, 1))], workers=2)
