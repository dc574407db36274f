"""Logging setup and the one structured line each request leaves (``key=value`` pairs).

Nothing secret goes in: tokens are never passed here, and a peer shows as a short hash of
its ZMQ identity so lines of one connection can be grouped without printing raw bytes.
"""

from __future__ import annotations

import hashlib
import logging
import sys
from collections.abc import Mapping
from typing import Any

REQUEST_LOGGER = "plansidecar.request"


def setup(level: str) -> None:
    """Log to stderr (stdout is for the single "serving ..." line)."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s %(message)s"))
    root = logging.getLogger("plansidecar")
    root.handlers[:] = [handler]
    root.setLevel(level.upper())
    root.propagate = False


def peer_id(identity: bytes) -> str:
    return hashlib.blake2b(identity, digest_size=4).hexdigest()


def _value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.1f}" if abs(value) >= 100 else f"{value:.3g}"
    text = str(value)
    if not text or any(c in text for c in ' ="\n'):
        return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")[:200] + '"'
    return text


def fields(values: Mapping[str, Any]) -> str:
    """``a=1 b="two words"``; None values are left out."""
    return " ".join(f"{k}={_value(v)}" for k, v in values.items() if v is not None)


def request_line(values: Mapping[str, Any]) -> None:
    logger = logging.getLogger(REQUEST_LOGGER)
    if logger.isEnabledFor(logging.INFO):  # formatting a plan's line costs ~0.1 ms of the event loop
        logger.info("request %s", fields(values))
