"""API token check, with a per-peer limit on bad tokens.

The token is compared in constant time and never logged. Peers are keyed by their address
(ZMQ's ``Peer-Address``), not their identity: a ROUTER gives every new connection a new
identity, so keying by identity would let a guesser reset its count by reconnecting.

Past the limit, a bad token is answered ``rate_limited`` and no longer logged one by one; the
right token is still accepted, so an agent with a stale token cannot lock out the other agents
on its host (which share its address). Guessing stays hopeless because tokens are long, and
the limit keeps a guesser from flooding the logs.
"""

from __future__ import annotations

import hmac
import logging
import time
from collections import OrderedDict

logger = logging.getLogger("plansidecar.auth")

_MAX_TRACKED_PEERS = 4096
"""Failure windows kept at once (oldest forgotten first), so a flood of addresses stays bounded."""


class TokenGate:
    """``check(token, peer)`` -> "ok" | "unauthorized" | "rate_limited"."""

    def __init__(self, token: str | None, limit: int = 10, window_s: float = 10.0) -> None:
        self._token = token.encode() if token else None
        self._limit = limit
        self._window_s = window_s
        self._failures: OrderedDict[str, tuple[float, int]] = OrderedDict()
        """peer -> (window start, bad tokens in it)."""

    @property
    def enabled(self) -> bool:
        return self._token is not None

    def check(self, token: str | None, peer: str) -> str:
        if self._token is None:
            return "ok"
        now = time.monotonic()
        start, count = self._failures.get(peer, (now, 0))
        if now - start > self._window_s:
            start, count = now, 0
        if token is not None and hmac.compare_digest(token.encode(), self._token):
            return "ok"
        if count >= self._limit:
            return "rate_limited"
        count += 1
        self._failures[peer] = (start, count)
        self._failures.move_to_end(peer)
        while len(self._failures) > _MAX_TRACKED_PEERS:
            self._failures.popitem(last=False)
        if count == self._limit:
            logger.warning("bad api tokens peer_address=%s count=%d window_s=%g: rate limiting",
                           peer, count, self._window_s)
        else:
            logger.info("bad api token peer_address=%s missing=%s", peer, token is None)
        return "unauthorized"
