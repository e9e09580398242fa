"""`cruise-dash` command line: one sub-command per module, bad input exits 2 with one line.

Each command module holds `add_arguments(parser)` and `run(args) -> int`; it parses and checks
its arguments (a `UsageError` for bad input, before any long work), calls the library
(`planner`, `sim_validation`) and prints. A command imports its own module only (`COMMANDS`,
by name): `cruise-dash simulate` does not load Dask, and a refused input costs the command's own
imports alone; `cruise-dash --help` imports them all, so a broken one fails loudly there.
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys
from types import ModuleType

from .errors import Interrupted, UsageError

DESCRIPTION = ("A JSBSim-verified validation harness for cruise-dash optimisation: plan periodic cruise-dash "
               "profiles of an F-4 (steady state, chattering, relaxation and averaging oscillations, the periodic "
               "optimum), fly them in JSBSim and on a point mass, and compare flown and predicted costs.")
COMMANDS = ("identify", "plan", "simulate", "validate", "sweep", "cache")   # each a module of this package


def command_module(name: str) -> ModuleType:
    """The module of command `name` (imported on first use)."""
    return importlib.import_module(f"{__name__}.{name}")


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one UsageError line instead of usage and exit."""

    def error(self, message: str):
        """Raise the message as one UsageError line (argparse would print usage and exit)."""
        raise UsageError(f"{self.prog}: {message}")


def summary(doc: str | None) -> str:
    """A module docstring's first paragraph as one line: a command's description in `--help`."""
    return " ".join((doc or "").strip().split("\n\n")[0].split())


def version() -> str:
    """This installation's version and the versions of the libraries its numbers come from."""
    import importlib.metadata as md

    libs = ", ".join(f"{n} {md.version(n)}" for n in ("jsbsim", "casadi", "numpy", "scipy", "rerun-sdk"))
    return f"cruise-dash {md.version('cruise-dash')} ({libs})"


class _Version(argparse.Action):
    """--version: `version()` as one line (argparse's own action would wrap it), then exit 0."""

    def __init__(self, option_strings, dest, **kw):
        super().__init__(option_strings, dest, nargs=0, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version())
        parser.exit()


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The `cruise-dash` parser with one sub-parser per command (only command `only` if given),
    each described by its module's docstring (`--help` of the command shows all of it)."""
    parser = OneLineParser(prog="cruise-dash", description=DESCRIPTION)
    parser.add_argument("--version", action=_Version,
                        help="print the versions of cruise-dash and of the libraries its numbers come from")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name in COMMANDS if only is None else (only,):
        module = command_module(name)
        p = sub.add_parser(name, help=summary(module.__doc__), description=summary(module.__doc__))
        module.add_arguments(p)
    return parser


# A value that starts with a minus and a digit ("-1.6kg/s", "-5"): never an option of this command
# line, but argparse reads "-1.6kg/s" as one (it only knows bare negative numbers)
_NEGATIVE_VALUE = re.compile(r"^-\.?\d")


def _join_negative_values(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """`--theta -1.6kg/s` -> `--theta=-1.6kg/s` for options that take a value, so that the
    option's own check reports the real error ("must be finite and >= 0")."""
    takes_value = set()
    for sub in (a for a in parser._actions if isinstance(a, argparse._SubParsersAction)):
        for p in sub.choices.values():
            takes_value |= {s for a in p._actions if a.nargs != 0 for s in a.option_strings}
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] in takes_value and i + 1 < len(argv) and _NEGATIVE_VALUE.match(argv[i + 1]):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    """Run one command; exit code 0 on success, 1 on a failed run, 2 on bad input, 130 on Ctrl-C."""
    try:
        argv = list(sys.argv[1:] if argv is None else argv)
        first = next((a for a in argv if not a.startswith("-")), None)
        parser = build_parser(first if first in COMMANDS else None)
        args = parser.parse_args(_join_negative_values(parser, argv))
        return int(command_module(args.command).run(args) or 0)
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        print(f"interrupted: {e}" if isinstance(e, Interrupted) else "interrupted", file=sys.stderr)
        return 130
