"""The one exception protocol/ raises: a request that cannot be accepted as sent."""

from __future__ import annotations


class ProtocolError(ValueError):
    """A request (or part of one) that breaks the wire contract.

    ``code`` is an :class:`~plansidecar.protocol.status.ErrorCode` or
    :class:`~plansidecar.protocol.status.PlanStatus` value; ``detail`` names the field.
    """

    def __init__(self, code: str, detail: str) -> None:
        super().__init__(f"{code}:{detail}")
        self.code = str(code)
        self.detail = detail

    @property
    def wire(self) -> str:
        return f"{self.code}:{self.detail}"
