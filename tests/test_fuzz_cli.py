"""A property-based fuzzer over every model kind and the CLI options (hypothesis).

Each generated input is an example model file with one to three lines mutated (a value replaced by
a hostile one, a key misspelt, a table renamed) and a command with its options, run through
``flexdyn.cli.main.main`` in-process. For every input the CLI must give either a result (exit 0)
or a flexdyn error (exit 2, one message naming the file, an option or the solver's time), and
never

- a traceback (any other exception escaping `main`),
- a hang (each case has `CASE_SECONDS`; a SIGALRM timer raises `Hang` in the run),
- a write outside ``--out`` (the working folder is listed before and after; the model file is
  unchanged).

The suite runs a small budget (`SUITE_EXAMPLES` per kind, derandomized so it is reproducible);
``benchmarks/fuzz.py`` runs the same properties at a large budget and prints the count.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import signal
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexdyn.cli.main import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CASE_SECONDS = 60.0
SUITE_EXAMPLES = int(os.environ.get("FLEXDYN_FUZZ_EXAMPLES", "10"))

# (example file, command, fixed options): cheap runs of every model kind
TARGETS = [
    ("fourbar.toml", "run", ["--method", "rigid"]),
    ("slider_crank.toml", "run", ["--method", "rigid"]),
    ("hydraulic_boom.toml", "run", ["--method", "rigid", "--case", "holding"]),
    ("percussion_arm.toml", "run", ["--method", "rigid"]),
    ("single_link.toml", "run", ["--method", "nonlinear", "--case", "quick"]),
    ("cantilever.toml", "static", []),
    ("portal_frame.toml", "modes", []),
]

HOSTILE_VALUES = [
    "0", "-1", "-0.0", "1e308", "-1e308", "1e-308", "1e30", "100000000000000000000000000000", "nan", "inf", "-inf",
    "true", '""', '"x"', '"-5 mm"', '"1 Hz"', '"1e400 m"', '"3 kg"', '"10^(9^9) m"', '"1 m^99"', '"90 deg"',
    "[]", "[0, 0, 0]", "[1e308, 1e308]", '["a", "b"]', "{}", "{ kind = \"sine\" }", '"$x$"', '"a/b"',
    '"' + "n" * 300 + '"', '"\\u0000"', "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]",
]

OPTIONS = {
    "run": [["--rho-inf", "5"], ["--rho-inf", "nan"], ["--rho-inf", "-1"], ["--nl-substeps", "0"], ["--segments", "0"],
            ["--damping", "-1"], ["--damping", "inf"], ["--substeps", "0"], ["--case", "nope"], ["--flexible", "bogus"],
            ["--initial-state", "undeformed"], [], [], []],
    "static": [["--no-self-weight"], [], []],
    "modes": [["--n", "0"], ["--n", "3"], ["--n", "-2"], ["--method", "dense"], ["--samples", "0"], [], [], []],
}

_ASSIGNMENT = re.compile(r"^(\s*)([A-Za-z0-9_\"\-.]+)(\s*=\s*)(.+)$")


class Hang(BaseException):
    """Raised by the per-case timer: the run took longer than `CASE_SECONDS`."""


@dataclass
class Tally:
    """What the fuzzer tried: inputs, results, flexdyn errors, and the inputs that escaped."""

    inputs: int = 0
    results: int = 0
    errors: int = 0
    escaped: list[str] = field(default_factory=list)


TALLY = Tally()


@contextlib.contextmanager
def _time_limit(seconds: float) -> Iterator[None]:
    def fire(signum: int, frame: object) -> None:
        raise Hang()

    previous = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def mutate(text: str, edits: list[tuple[int, int, int]]) -> str:
    """Apply ``(line choice, action, value choice)`` edits to the assignment lines of ``text``."""
    lines = text.splitlines()
    targets = [i for i, line in enumerate(lines) if _ASSIGNMENT.match(line) and not line.lstrip().startswith("#")]
    tables = [i for i, line in enumerate(lines) if line.startswith("[") and not line.startswith("[[")]
    for line_choice, action, value_choice in edits:
        if action == 3 and tables:  # rename a table (a typo or a hostile name)
            i = tables[line_choice % len(tables)]
            head = lines[i].split("#")[0].strip().strip("[]")
            parts = head.rsplit(".", 1)
            names = ['"ro$ck"', '"a/b"', "x" * 70, parts[-1] + "x"]
            lines[i] = "[" + (parts[0] + "." if len(parts) == 2 else "") + names[value_choice % len(names)] + "]"
            continue
        if not targets:
            break
        i = targets[line_choice % len(targets)]
        match = _ASSIGNMENT.match(lines[i])
        if match is None:  # an earlier edit of these removed this line
            continue
        indent, key, eq, _ = match.groups()
        if action == 0:  # a hostile value
            lines[i] = f"{indent}{key}{eq}{HOSTILE_VALUES[value_choice % len(HOSTILE_VALUES)]}"
        elif action == 1:  # a misspelt key
            lines[i] = f"{indent}{key.strip(chr(34))}_{eq}{match.group(4)}"
        else:  # the line removed
            lines[i] = ""
    return "\n".join(lines) + "\n"


def _snapshot(folder: Path) -> dict[str, float]:
    return {str(p.relative_to(folder)): p.stat().st_mtime for p in folder.rglob("*") if not p.is_symlink()}


def check_one(folder: Path, example: str, command: str, fixed: list[str], option: list[str],
              edits: list[tuple[int, int, int]], plots: bool) -> None:
    """Run one generated input and record it; raise AssertionError if it escaped the promises."""
    text = mutate((EXAMPLES / example).read_text(), edits)
    work = folder / f"case{TALLY.inputs}"
    work.mkdir()
    model = work / "model.toml"
    model.write_text(text)
    out = work / "out"
    argv = [command, str(model), *fixed, *option, "--out", str(out)]
    if command == "run":
        argv += ["--quiet"] + ([] if plots else ["--no-plots"])
    before = _snapshot(work)
    TALLY.inputs += 1
    stderr = io.StringIO()
    label = f"{example} {edits} {option}"
    cwd = os.getcwd()
    try:
        os.chdir(work)
        with _time_limit(CASE_SECONDS), contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)
    except Hang:
        TALLY.escaped.append(f"hang > {CASE_SECONDS} s: {label}")
        raise AssertionError(TALLY.escaped[-1]) from None
    except SystemExit as exc:  # argparse rejects an option: its usage message and exit 2
        code = int(exc.code or 0)
    except BaseException as exc:  # noqa: BLE001 - anything else escaping main is a traceback
        TALLY.escaped.append(f"{type(exc).__name__}: {exc} ({label})")
        raise AssertionError(TALLY.escaped[-1]) from exc
    finally:
        os.chdir(cwd)
    message = stderr.getvalue()
    after = _snapshot(work)
    outside = [p for p in after if p not in before and not (p == "out" or p.startswith("out/") or p.startswith(".out."))]
    changed = [p for p in before if p in after and after[p] != before[p] and not p.startswith("out")]
    problems = []
    if outside or changed or model.read_text() != text:
        problems.append(f"wrote outside --out: {outside or changed}")
    if code == 0:
        TALLY.results += 1
    elif code == 2:
        TALLY.errors += 1
        if not message.startswith(("flexdyn ", "usage: flexdyn")):
            problems.append(f"error without the flexdyn prefix: {message[:200]!r}")
        elif "usage:" not in message and not any(s in message for s in (str(model), "option", "--", "t = ")):
            problems.append(f"error names neither the file, an option nor the time: {message[:200]!r}")
    else:
        problems.append(f"exit {code}: {message[:200]!r}")
    if problems:
        TALLY.escaped.append(f"{'; '.join(problems)} ({label})")
        raise AssertionError(TALLY.escaped[-1])


# no edit at all now and then: the unmutated model with hostile or plain options must give a result or an error too
EDITS = st.lists(st.tuples(st.integers(0, 500), st.integers(0, 3), st.integers(0, 500)), min_size=0, max_size=3)


def fuzz_target(index: int, max_examples: int, derandomize: bool, folder: Path) -> None:
    """Run the property for ``TARGETS[index]`` with hypothesis at ``max_examples``."""
    example, command, fixed = TARGETS[index]

    @settings(max_examples=max_examples, deadline=None, derandomize=derandomize, database=None,
              suppress_health_check=list(HealthCheck))
    @given(edits=EDITS, option=st.sampled_from(OPTIONS[command]), plots=st.booleans())
    def prop(edits: list[tuple[int, int, int]], option: list[str], plots: bool) -> None:
        check_one(folder, example, command, fixed, option, edits, plots)

    prop()


def test_fuzz_every_model_kind_and_the_cli_options(tmp_path: Path) -> None:
    start = TALLY.inputs
    for index in range(len(TARGETS)):
        fuzz_target(index, SUITE_EXAMPLES, True, tmp_path)
    assert TALLY.inputs - start >= len(TARGETS) * SUITE_EXAMPLES // 2  # hypothesis ran, not skipped
    assert not TALLY.escaped
