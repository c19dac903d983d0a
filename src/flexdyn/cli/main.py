"""The ``flexdyn`` command: a thin layer over the public API.

Each subcommand is a module of this package (``validate``, ``modes``, ``static``, ``run``,
``study``) with ``add_parser(subparsers)`` and ``run(args) -> int``. Errors that flexdyn raises on
purpose are printed as one clear message with exit code 2; anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Sequence
from typing import Any

from flexdyn import __version__
from flexdyn.allocator import keep_freed_memory
from flexdyn.errors import FlexdynError, TerminationRequested
from flexdyn.io import check_output_dir, remove_partial_outputs

SUBCOMMANDS = ("validate", "modes", "static", "run", "study", "sweep", "show", "design")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexdyn",
        description="Elastic deviation of manipulators from their rigid-body path (KED and nonlinear FE).",
    )
    parser.add_argument("--version", action="version", version=f"flexdyn {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"flexdyn.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"flexdyn.cli.{name}":
                continue  # subcommand not built yet
            raise
        module.add_parser(sub)
    return parser


def _warning_printer(command: str) -> Any:
    """flexdyn's own warnings as one line for the user, not Python's file:line form."""
    default = warnings.showwarning

    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        if f"{os.sep}flexdyn{os.sep}" in filename:
            print(f"{command}: warning: {message}", file=sys.stderr)
        else:
            default(message, category, filename, lineno, file, line)

    return show


def _terminate(signum: int, frame: object) -> None:
    raise TerminationRequested()


def main(argv: Sequence[str] | None = None) -> int:
    # SIGTERM is handled from the first moment (building the parser imports every subcommand,
    # which takes a while); handlers can only be installed from the main thread
    handle_term = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if handle_term else None
    command = "flexdyn"
    keep_freed_memory()  # this process is ours: keep freed arrays for reuse (flexdyn.allocator)
    try:
        args = build_parser().parse_args(argv)
        command = f"flexdyn {args.command}"
        shown = warnings.showwarning
        warnings.showwarning = _warning_printer(command)
        out = getattr(args, "out", None)
        if out is not None:  # refuse an unsafe --out before any work is done
            model = getattr(args, "model", None)
            check_output_dir(out, protect=[model] if model is not None else [])
        return int(args.handler(args))
    except FlexdynError as exc:
        print(f"{command}: error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"{command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader went away (`flexdyn modes M | head`): not an error of ours; keep the
        # interpreter from complaining again when it flushes stdout at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        remove_partial_outputs()
        print(f"{command}: interrupted; no partial results left behind",
              file=sys.stderr)
        return 130
    except TerminationRequested:
        remove_partial_outputs()
        print(f"{command}: terminated; no partial results left behind",
              file=sys.stderr)
        return 143
    finally:
        if command != "flexdyn":
            warnings.showwarning = shown
        if handle_term:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
