"""Everything plansidecar.client raises, as one small tree. Catch by meaning, never by message.

::

    PlanSidecarError                       base of every error below
    ├── InvalidRequestError (ValueError)   refused before sending: a field breaks protocol/ rules
    ├── ServerError (RuntimeError)         the server answered {"error": "code:detail"}
    ├── PlanningError (RuntimeError)       a plan outcome with success false (.status, .code)
    ├── UnusablePlanError (RuntimeError)   success true, but the plan commands nothing usable
    ├── PlannerTimeoutError (TimeoutError) no reply within timeout_ms (a late reply is dropped)
    └── PlannerConnectionError (ConnectionError)
                                           no usable reply: unreadable bytes, not a map, no
                                           request_id, a broken socket, or a closed client

The builtin second bases keep the strands-robots MoveIt2Policy contract: code that catches
``RuntimeError`` around ``get_actions`` (server errors, failed plans) or ``ValueError`` around
bad goals keeps working, and ``except TimeoutError`` / ``except ConnectionError`` catch ours.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .results import PlanResult

RETRYABLE_SERVER_CODES = frozenset({"overloaded", "rate_limited", "shutting_down"})
"""Server error codes that say "not now" rather than "not this request"."""


def split_status(status: str) -> tuple[str, str]:
    """``"code:detail"`` -> ``("code", "detail")``; a bare code gets an empty detail."""
    code, _, detail = str(status).partition(":")
    return code, detail


class PlanSidecarError(Exception):
    """Base class of every error plansidecar.client raises on purpose."""


class InvalidRequestError(PlanSidecarError, ValueError):
    """A request the client refused to send: the server would refuse it the same way.

    ``code`` is the protocol status (``invalid_request`` or ``invalid_goal``); ``detail`` names
    the field and the problem.
    """

    def __init__(self, code: str, detail: str) -> None:
        super().__init__(f"{code}:{detail}")
        self.code = str(code)
        self.detail = detail


class ServerError(PlanSidecarError, RuntimeError):
    """The server answered ``{"error": "code:detail"}``: the request got no plan outcome.

    ``code`` is one of :class:`plansidecar.protocol.ErrorCode` (``unauthorized``,
    ``overloaded``, ``internal_error`` ...); ``detail`` is for humans.
    """

    def __init__(self, error: str, endpoint: str) -> None:
        self.error = str(error)
        self.code, self.detail = split_status(self.error)
        self.endpoint = endpoint
        super().__init__(f"server error on {endpoint!r}: {self.error}")

    @property
    def retryable(self) -> bool:
        """Whether the same request may succeed later unchanged (overloaded, rate limited ...)."""
        return self.code in RETRYABLE_SERVER_CODES


class PlanningError(PlanSidecarError, RuntimeError):
    """A plan request that ran and failed: ``success`` false with a ``status`` code.

    ``status`` is the full ``code:detail`` string; ``code`` is one of
    :class:`plansidecar.protocol.PlanStatus` (``no_ik_solution``, ``goal_in_collision`` ...).
    ``result`` is the typed reply, when the failure came from one.
    """

    def __init__(self, message: str, status: str, result: PlanResult | None = None) -> None:
        super().__init__(message)
        self.status = str(status)
        self.code, self.detail = split_status(self.status)
        self.result = result


class UnusablePlanError(PlanSidecarError, RuntimeError):
    """The server reported success for a plan that cannot command the robot.

    An empty trajectory, a row with no joint value, or joint names that collide once mapped
    onto action keys: a plan that commands nothing is a failure, not a no-op.
    """


class PlannerTimeoutError(PlanSidecarError, TimeoutError):
    """No reply within ``timeout_ms``. A reply that arrives later is discarded."""

    def __init__(self, endpoint: str, timeout_ms: int, endpoints: tuple[str, ...]) -> None:
        self.endpoint = endpoint
        self.timeout_ms = timeout_ms
        super().__init__(
            f"no reply to {endpoint!r} within {timeout_ms} ms from {', '.join(endpoints)}; "
            "is the server running there, and is timeout_ms longer than allowed_planning_time?"
        )


class PlannerConnectionError(PlanSidecarError, ConnectionError):
    """The peer gave no usable reply (or the client cannot talk to it at all).

    Raised for a reply that is not one msgpack map or carries no ``request_id`` (the peer is
    not a plansidecar server), a socket that broke, a call on a closed client, and endpoints
    that cannot be connected to.
    """

    def __init__(self, message: str, *, reply: Any = None) -> None:
        super().__init__(message)
        self.reply = reply
