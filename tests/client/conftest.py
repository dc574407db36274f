"""Fixtures for the client tests that need no planning server."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest
from client_peers import ScriptedPeer, echoing

from plansidecar.client import PlannerPolicy


@pytest.fixture
def make_policy() -> Iterator[Callable[..., PlannerPolicy]]:
    """Build policies that are closed after the test."""
    made: list[PlannerPolicy] = []

    def make(**kwargs: Any) -> PlannerPolicy:
        policy = PlannerPolicy(**kwargs)
        made.append(policy)
        return policy

    yield make
    for policy in made:
        policy.close()


@pytest.fixture
def recorder() -> Iterator[ScriptedPeer]:
    """A loopback peer that records requests and answers each with ``{"status": "ok"}``."""
    with ScriptedPeer(echoing({"status": "ok"})) as peer:
        yield peer
