"""ROUTER envelopes: which frames route a message back, and which one is its body.

A ROUTER socket prefixes each incoming message with the peer's identity frame. What follows
depends on the peer:

* REQ peers (the published strands-robots MoveIt2Policy) send ``[empty, body]``; a REQ socket
  drops a reply that does not come back as ``[identity, empty, body]``.
* DEALER peers send ``[body]`` or, mimicking REQ, ``[empty, body]``.

So everything up to and including the last empty delimiter is the routing envelope, the
single frame after it is the body, and a reply is sent back with exactly the envelope the
request came with. Any other frame layout is answered (with the same envelope) as malformed,
because a REQ peer that gets no reply is stuck for good.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Envelope:
    """The routing frames of one request (identity, and the delimiter when the peer sent one)."""

    routing: tuple[bytes, ...]

    @property
    def identity(self) -> bytes:
        return self.routing[0]

    def reply(self, body: bytes) -> list[bytes]:
        """The frames that carry ``body`` back to the peer that sent the request."""
        return [*self.routing, body]


@dataclass(frozen=True, slots=True)
class Incoming:
    envelope: Envelope
    body: bytes | None
    """None when the frames do not hold exactly one body frame after the envelope."""


def split_frames(frames: list[bytes]) -> Incoming:
    """Split a ROUTER message into its envelope and its body.

    ``frames[0]`` is the identity ROUTER added. An empty frame right after it is REQ's
    delimiter; the one frame after that is the body. Anything else (no body, several body
    frames) gives ``body=None`` with an envelope that still routes a reply.
    """
    identity = frames[0]
    rest = frames[1:]
    if rest and rest[0] == b"":
        envelope = Envelope((identity, b""))
        rest = rest[1:]
    else:
        envelope = Envelope((identity,))
    body = rest[0] if len(rest) == 1 else None
    return Incoming(envelope, body)
