"""Panda arm states the tests share (the seven arm joints, in order)."""

from __future__ import annotations

READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
"""The SRDF's "ready" state, rounded as agents send it; a list, as the wire carries it. Shared
by every test that imports it: splice it (``[-1.2, *READY[1:]]``), never change it in place."""
