"""Command line: ``tvc-cosim paper | linearize | build | run | validate | size | sweep``.

One module per command group; each adds its subcommands with ``register``. Library errors
(``CosimError``) end as ``error: ...`` on stderr with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import sys

from cosim.cli import paper, simulation, sizing
from cosim.cli.common import UsageError
from cosim.physics.errors import CosimError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tvc-cosim", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True)
    for group in (paper, simulation, sizing):
        group.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (CosimError, UsageError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
