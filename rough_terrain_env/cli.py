"""The ``rough-terrain`` command line.

Each subcommand lives in its own module and registers itself here through a ``register``
function that adds its parser; this file only dispatches. Output that a script reads goes to
``--json`` (a path; alone or as ``-``, standard output); errors go to standard error in one line
that names the offending argument, with exit status 2 (130 after Ctrl-C). What the commands do
with existing files is in :mod:`rough_terrain_env.commands._output`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from rough_terrain_env import __version__, _core
from rough_terrain_env.commands import (
    bench,
    benchmark,
    diagnose,
    field_check,
    field_twin,
    predict,
    reproduce,
    robustness,
    scorecard,
    sobol,
    uncertainty,
    validate,
)

#: Modules providing subcommands, each with ``register(subparsers) -> None`` that sets
#: ``func`` on its parser to a callable taking the parsed namespace and returning an exit code.
COMMANDS = (validate, bench, reproduce, scorecard, sobol, uncertainty, predict, benchmark,
            robustness, field_check, field_twin, diagnose)


class _Parser(argparse.ArgumentParser):
    """Reports a usage error in one line naming the argument (exit status 2); its
    subcommands' parsers are of this class too."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    """The full parser (also used by the tests)."""
    parser = _Parser(
        prog="rough-terrain",
        description="Rough-terrain mobile robot simulator: the studies of Golda's MIT thesis.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rough-terrain`` script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except (ValueError, OSError, _core.RoughTerrainError) as exc:
        # Bad arguments, unreadable files, and what the core rejects (unknown parameter or
        # effect names, invalid values, a diverged run): one line naming it, exit status 2.
        print(f"rough-terrain {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"rough-terrain {args.command}: error: out of memory (are the sizes what you "
              f"meant?)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # A command that keeps partial results (chunk folders) says where in `on_interrupt`.
        hint = getattr(args, "on_interrupt", None)
        print(f"rough-terrain {args.command}: interrupted" + (f"; {hint}" if hint else ""),
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
