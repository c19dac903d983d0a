"""Ctrl-C and SIGTERM stop a run cleanly: one line, exit 130/143, no partial folder, previous
results intact; results follow the user's umask."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from flexdyn.cli.main import main
from flexdyn.io import OUTPUT_MARKER, atomic_output_dir, atomic_write_text

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SRC = Path(__file__).resolve().parents[1] / "src"


def _start_run(out: Path, cwd: Path) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "flexdyn.cli.main", "run", str(EXAMPLES / "forging_dds.toml"),
           "--case", "lifting", "--method", "ked", "--out", str(out), "--quiet"]
    # a shell without job control starts background jobs with SIGINT ignored, and Python then
    # installs no KeyboardInterrupt handler: give the child the disposition a terminal gives
    return subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_partial(folder: Path, process: subprocess.Popen[str], limit_s: float = 120.0) -> bool:
    """Poll until the run starts writing (its partial folder appears); False if it ended first."""
    end = time.monotonic() + limit_s
    while time.monotonic() < end and process.poll() is None:
        if any(p.name.startswith(".out.partial-") for p in folder.iterdir()):
            return True
        time.sleep(0.002)
    return False


@pytest.mark.parametrize(("signum", "code", "word"), [(signal.SIGTERM, 143, "terminated"),
                                                      (signal.SIGINT, 130, "interrupted")])
def test_signal_while_writing_removes_partial_folder_and_keeps_previous(tmp_path, signum, code, word) -> None:
    out = tmp_path / "out"
    assert main(["run", str(EXAMPLES / "fourbar.toml"), "--out", str(out), "--no-plots", "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    process = _start_run(out, tmp_path)
    writing = _wait_for_partial(tmp_path, process)
    process.send_signal(signum)
    _, err = process.communicate(timeout=120)
    if not writing:  # the run finished before the signal: nothing to test on this machine's speed
        pytest.fail(f"the run ended before it started writing (exit {process.returncode}): {err}")
    assert process.returncode == code, err
    assert "Traceback" not in err and err.strip().count("\n") == 0 and word in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    # the previous results, or (a signal held through the final swap) the new ones whole
    assert after == before or {"summary.json", "results.csv", OUTPUT_MARKER} <= set(after)


def test_sigterm_during_computation_leaves_nothing(tmp_path, monkeypatch, capsys) -> None:
    # in-process, so the signal cannot arrive before the handler exists (python start-up under
    # load takes seconds); a 3D flexible run of ~2 s CPU, which the timer cannot miss (a warm 2D
    # run can finish first); a no-op fallback handler guards the test runner should it come late
    monkeypatch.chdir(tmp_path)
    fallback = signal.signal(signal.SIGTERM, lambda *_: None)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGTERM))
    try:
        timer.start()
        code = main(["run", str(EXAMPLES / "percussion_arm.toml"), "--method", "nonlinear", "--out", "out", "--quiet"])
    finally:
        timer.cancel()
        signal.signal(signal.SIGTERM, fallback)
    err = capsys.readouterr().err
    assert code == 143, f"the run ended before the signal (exit {code}); {err}"
    assert "terminated" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_results_follow_the_umask(tmp_path) -> None:
    previous = os.umask(0o022)
    try:
        with atomic_output_dir(tmp_path / "res") as work:
            atomic_write_text(work / "summary.json", "{}")
        folder = tmp_path / "res"
        assert folder.stat().st_mode & 0o777 == 0o755
        assert (folder / "summary.json").stat().st_mode & 0o777 == 0o644
        os.umask(0o077)
        with atomic_output_dir(tmp_path / "res") as work:
            atomic_write_text(work / "summary.json", "{}")
        assert folder.stat().st_mode & 0o777 == 0o700
        assert (folder / "summary.json").stat().st_mode & 0o777 == 0o600
    finally:
        os.umask(previous)


def _children(pid: int) -> set[int]:
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            found |= {int(c) for c in (task / "children").read_text().split()}
        except FileNotFoundError:  # a thread (a progress bar's monitor, say) ended since the listing
            continue
    return found


def _alive(pid: int) -> bool:
    """Running, not a zombie waiting to be reaped (a dead orphan is reaped by init)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc to see the workers")
@pytest.mark.parametrize(("group", "signum", "code", "word"), [(True, signal.SIGINT, 130, "interrupted"),
                                                               (False, signal.SIGTERM, 143, "terminated")])
def test_signal_stops_the_parallel_study_and_its_workers(tmp_path, group, signum, code, word) -> None:
    # Ctrl-C reaches the whole foreground process group (the study and its workers), `kill PID`
    # the study alone: either way the study must end its workers, write nothing and keep the
    # previous results; the study's computing part lasts seconds, so the signal lands inside it
    out = tmp_path / "out"
    with atomic_output_dir(out) as work:
        atomic_write_text(work / "summary.json", '{"previous": true}\n')
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "flexdyn.cli.main", "study", "forging", "--quick", "--workers", "2", "--out", str(out)]
    process = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=_default_sigint, start_new_session=True)
    try:
        end = time.monotonic() + 120.0
        workers: set[int] = set()
        while len(workers) < 2 and time.monotonic() < end and process.poll() is None:
            workers = _children(process.pid)
            time.sleep(0.01)
        assert len(workers) == 2, f"the study did not start 2 workers (exit {process.poll()})"
        time.sleep(0.5)  # into their work
        sent = time.monotonic()
        os.killpg(process.pid, signum) if group else process.send_signal(signum)
        _, err = process.communicate(timeout=60)
        took = time.monotonic() - sent
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == code, err
    assert "Traceback" not in err and word in err, err
    # ~0.1 s when the machine is idle; the bound leaves room for a loaded machine, not for a hang
    assert took < 10.0, f"the study took {took:.1f} s to stop"
    assert not [pid for pid in workers if _alive(pid)], "a worker outlived the study"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
