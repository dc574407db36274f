"""``plansidecar``: one command, one module per subcommand.

Each module in :data:`SUBCOMMANDS` defines ``add_parser(subparsers)``, which registers its
parser and sets ``run=<function(args) -> int>``. Modules import nothing heavy at import time
(the planning stack loads only inside ``run``), so ``plansidecar --help`` and
``plansidecar ping`` stay fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

SUBCOMMANDS = ("serve", "ping", "keygen", "robots", "plan", "plot", "view")

SECRET_VALUED = ("--api-token", "--token", "--curve-secret-key", "--curve-server-key")
"""Options whose value is a key or token, which may begin with '-' (Z85 has it in its alphabet)."""


class CliError(Exception):
    """A mistake the user can fix: printed as one line, exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="plansidecar", description="Shared motion-planning server and tools.")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            continue  # a subcommand not written yet
        module.add_parser(subparsers)
    return parser


def attach_secret_values(argv: Sequence[str]) -> list[str]:
    """``--curve-server-key -abc…`` → ``--curve-server-key=-abc…``.

    argparse reads a value that begins with '-' as the next option, so one key in 85 would be
    refused as "expected one argument". Only the options in :data:`SECRET_VALUED` are joined:
    elsewhere a leading '-' still means an option, as the user expects.
    """
    out: list[str] = []
    items = iter(argv)
    for arg in items:
        if arg == "--":
            out.append(arg)
            out.extend(items)
            break
        value = next(items, None) if arg in SECRET_VALUED else None
        out.append(arg if value is None else f"{arg}={value}")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(attach_secret_values(sys.argv[1:] if argv is None else argv))
    try:
        return int(args.run(args) or 0)
    except CliError as exc:
        print(f"plansidecar {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
