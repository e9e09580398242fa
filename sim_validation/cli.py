"""`cruise-dash` command line: one sub-command per module, bad input exits 2 with one line."""
from __future__ import annotations

import argparse
import importlib
import sys

# sub-command name -> module holding `add_arguments(parser)` and `run(args) -> int`
COMMANDS = {
    "identify": "sim_validation.identify_command",
    "plan": "sim_validation.plan_command",
    "simulate": "sim_validation.simulate_command",
    "validate": "sim_validation.validate_command",
}


from sim_validation.errors import UsageError  # noqa: F401  (re-exported: commands raise it)


class OneLineParser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse prints usage and more; we want one line
        raise UsageError(f"{self.prog}: {message}")


def build_parser(available: dict[str, object]) -> argparse.ArgumentParser:
    parser = OneLineParser(prog="cruise-dash", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name, module in available.items():
        p = sub.add_parser(name, help=(module.__doc__ or "").strip().splitlines()[0])
        module.add_arguments(p)
    return parser


def _available() -> dict[str, object]:
    out = {}
    for name, modname in COMMANDS.items():
        try:
            out[name] = importlib.import_module(modname)
        except ModuleNotFoundError as e:
            if e.name != modname:  # a real missing dependency, not a command not written yet
                raise
    return out


def main(argv: list[str] | None = None) -> int:
    available = _available()
    try:
        args = build_parser(available).parse_args(argv)
        return int(available[args.command].run(args) or 0)
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    # run as a module, this file is __main__: dispatch through the package's copy so that
    # sub-commands and this entry point share one UsageError class
    from sim_validation.cli import main as _main

    sys.exit(_main())
