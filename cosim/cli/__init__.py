"""Command line: ``tvc-cosim paper | linearize | build | run | validate | size | sweep``.

One module per command group; each adds its subcommands with ``register``. Library errors
(``CosimError``) end as one line ``error: ...`` on stderr with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import sys

from cosim.cli import paper, simulation, sizing
from cosim.cli.common import UsageError
from cosim.physics.errors import CosimError


class _Parser(argparse.ArgumentParser):
    """argparse with a usage error as one line ``error: ...`` and exit status 2."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tvc-cosim", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True)
    for group in (paper, simulation, sizing):
        group.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exit_:                 # --help (0) or a usage error (2, already printed)
        return int(exit_.code or 0)
    try:
        return args.func(args)
    except (CosimError, UsageError) as err:
        one_line = getattr(err, "one_line", None)        # a list of problems (SystemValidationError)
        message = one_line() if one_line else " ".join(str(err).split("\n"))
        print(f"error: {message}", file=sys.stderr)
        return 2
