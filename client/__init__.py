"""plansidecar.client: talk to a plansidecar server with only pyzmq and msgpack installed.

* :class:`AsyncPlannerClient` - asyncio; many concurrent calls share one DEALER socket.
* :class:`PlannerClient` - the same client, blocking, callable from any thread or loop.
* :class:`PlannerPolicy` / :func:`create_policy` - the strands-robots MoveIt2Policy contract.

Errors are one tree rooted at :class:`PlanSidecarError` (see :mod:`plansidecar.client.errors`).
Importing this package never imports numpy or the planning stack.
"""

from .endpoints import DEFAULT_ENDPOINT, tcp_endpoint
from .errors import (
    InvalidRequestError,
    PlannerConnectionError,
    PlannerTimeoutError,
    PlanningError,
    PlanSidecarError,
    ServerError,
    UnusablePlanError,
)
from .policy import PlannerPolicy, create_policy
from .request_data import PLAN_OPTIONS
from .results import PlanResult
from .sync import PlannerClient
from .transport import DEFAULT_TIMEOUT_MS, AsyncPlannerClient

__all__ = [
    "DEFAULT_ENDPOINT", "DEFAULT_TIMEOUT_MS", "PLAN_OPTIONS", "AsyncPlannerClient", "InvalidRequestError",
    "PlanResult", "PlanSidecarError", "PlannerClient", "PlannerConnectionError", "PlannerPolicy",
    "PlannerTimeoutError", "PlanningError", "ServerError", "UnusablePlanError", "create_policy", "tcp_endpoint",
]
