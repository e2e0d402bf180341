"""The ``aerolab`` command: one subcommand per domain, each in a module of its own.

Each domain module has ``register(subparsers)``, which adds its parser and sets ``func`` to a
function taking the parsed arguments and returning an exit status. An `InputError` anywhere becomes
one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from aerolab import __version__
from aerolab.errors import InputError

#: Domain modules under ``aerolab.cli``, in the order ``--help`` lists them.
DOMAINS = ("demo", "laminate", "sysid", "airfoil", "rotor")


def add_domain(subparsers, name: str, help: str, description: str):
    """Add the parser of the domain ``name``; returns its subcommands' ``subparsers``. Without a
    subcommand, ``aerolab NAME`` prints the domain's help."""
    p = subparsers.add_parser(name, help=help, description=description)
    p.set_defaults(func=lambda args: p.print_help() or 0)
    return p.add_subparsers(dest=f"{name}_command", metavar="SUBCOMMAND")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="aerolab",
        description="Parallel design optimization and flight-test identification.",
    )
    parser.add_argument("--version", action="version", version=f"aerolab {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in DOMAINS:
        importlib.import_module(f"aerolab.cli.{name}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``aerolab`` command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        message = " ".join(str(exc).split())
        print(f"aerolab: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("aerolab: interrupted", file=sys.stderr)
        return 130
