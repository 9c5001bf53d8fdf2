"""The `previo` command line. Each subcommand lives in previo/commands/<name>.py and exposes
`register(subparsers)`, which adds its parser and sets `func(args) -> int`."""

from __future__ import annotations

import argparse
import importlib
import sys

# Subcommand modules, in the order `previo --help` lists them.
COMMAND_MODULES = [
    "previo.commands.run",
    "previo.commands.demo",
    "previo.commands.eval",
    "previo.commands.report",
    "previo.commands.batch",
    "previo.commands.reproduce",
    "previo.commands.bench",
    "previo.commands.sim",
    "previo.commands.info",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="previo", description="Visual-inertial navigation toolkit.")
    parser.add_argument("--version", action="version", version=f"previo {importlib.import_module('previo').__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # e.g. `previo eval ... | head`
        sys.stderr.close()
        return 0
    except (ValueError, FileNotFoundError, RuntimeError) as e:  # user-facing errors: one clear line
        print(f"previo {args.command}: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
