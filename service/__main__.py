"""``python -m plansidecar.service [serve] [options]``: the same server as ``plansidecar serve``."""

from __future__ import annotations

import sys

from .cli import SUBCOMMANDS, main

argv = sys.argv[1:]
if not argv or argv[0] not in (*SUBCOMMANDS, "-h", "--help"):
    argv = ["serve", *argv]
sys.exit(main(argv))
