"""`cruise-dash` command line: one sub-command per module, bad input exits 2 with one line.

Each command module holds `add_arguments(parser)` and `run(args) -> int`; it parses and checks
its arguments (a `UsageError` for bad input, before any long work), calls the library
(`planner`, `sim_validation`) and prints. The modules are imported here by name: a missing or
broken one fails the command line loudly instead of hiding a sub-command.
"""
from __future__ import annotations

import argparse
import sys
from types import ModuleType

from . import identify, plan, simulate, validate
from .errors import UsageError

COMMANDS: dict[str, ModuleType] = {"identify": identify, "plan": plan, "simulate": simulate,
                                   "validate": validate}


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one UsageError line instead of usage and exit."""

    def error(self, message: str):
        """Raise the message as one UsageError line (argparse would print usage and exit)."""
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The `cruise-dash` parser with one sub-parser per command."""
    parser = OneLineParser(prog="cruise-dash", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name, module in COMMANDS.items():
        p = sub.add_parser(name, help=(module.__doc__ or "").strip().splitlines()[0])
        module.add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; exit code 0 on success, 1 on a failed run, 2 on bad input, 130 on Ctrl-C."""
    try:
        args = build_parser().parse_args(argv)
        return int(COMMANDS[args.command].run(args) or 0)
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
