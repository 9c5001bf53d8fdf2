"""The `previo` command line. Each subcommand lives in previo/commands/<name>.py and exposes
`add_arguments(parser)`, which adds its options and sets `func(args) -> int`.

Only the chosen subcommand's module is imported (the others are listed by their help line alone), so
that `previo --help` and `previo --version` do not load numpy, the pipeline or scipy."""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# Subcommands, in the order `previo --help` lists them, with their one-line help.
COMMANDS = {
    "run": "run the VIO pipeline on a dataset (EuRoC folder, ROS bag, track file)",
    "demo": "render a short sequence, run, evaluate and report it",
    "eval": "ATE and RPE of an estimate against ground truth",
    "report": "HTML report of a run directory (trajectory, errors, timing, biases) or of a batch directory",
    "batch": "many runs at once: dataset suites, config sweeps, Monte Carlo seeds (Ray)",
    "reproduce": "reproduce a table or figure of the seed papers",
    "bench": "run the benchmarks of a checkout's bench/ (found from the current directory up)",
    "sim": "simulate a scenario and write it as a EuRoC ASL folder",
    "info": "summarize a dataset (streams, rates, gaps, calibration)",
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; `command` (a name of COMMANDS) gets its full options, the others their help line."""
    parser = argparse.ArgumentParser(prog="previo", description="Visual-inertial navigation toolkit.")
    parser.add_argument("--version", action="version", version=f"previo {importlib.import_module('previo').__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, help_line in COMMANDS.items():
        p = sub.add_parser(name, help=help_line, description=help_line)
        if name == command:
            importlib.import_module(f"previo.commands.{name}").add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    if command == "run":
        # numpy's BLAS on one thread, as OpenCV in the run's image source (the speed requirement is for one
        # core); only effective before numpy is imported, and a value already set is kept. Its idle pool
        # spun 0.3-0.4 s of CPU in a 30 s run (docs/measurements/frontend_speed.md).
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    parser = build_parser(command if command in COMMANDS else None)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:  # Ctrl-C outside a run's loop (which stops between frames and writes the run)
        print(f"previo {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `previo eval ... | head`
        sys.stderr.close()
        return 0
    except (ValueError, FileNotFoundError, FileExistsError, NotADirectoryError, RuntimeError) as e:
        print(f"previo {args.command}: error: {e}", file=sys.stderr)  # user-facing errors: one clear line
        return 1


if __name__ == "__main__":
    sys.exit(main())
