"""Subcommands of the `previo` command line (see previo/cli.py)."""
