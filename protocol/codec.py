"""msgpack encoding of request and reply bodies, with decode-time bounds.

The decoder refuses bytes that are not exactly one msgpack value, containers deeper than
:data:`~plansidecar.protocol.limits.MAX_NESTING`, and arrays, maps or strings past their
limits, so a hostile body costs the server at most one bounded parse.
"""

from __future__ import annotations

from itertools import chain
from typing import Any

import msgpack

from .errors import ProtocolError
from .limits import MAX_ARRAY_LEN, MAX_MESSAGE_BYTES, MAX_NESTING, MAX_STR_LEN
from .status import ErrorCode


def encode(message: dict[str, Any]) -> bytes:
    """Pack one reply or request map (str and bytes kept distinct on the wire)."""
    return msgpack.packb(message, use_bin_type=True)


def decode(body: bytes, max_bytes: int = MAX_MESSAGE_BYTES) -> Any:
    """Unpack exactly one bounded msgpack value; raise ProtocolError(MALFORMED) otherwise."""
    if len(body) > max_bytes:
        raise ProtocolError(ErrorCode.MALFORMED, f"message of {len(body)} bytes exceeds {max_bytes}")
    try:
        value = msgpack.unpackb(
            body,
            raw=False,
            strict_map_key=True,
            max_str_len=MAX_STR_LEN,
            max_bin_len=MAX_STR_LEN,
            max_array_len=MAX_ARRAY_LEN,
            max_map_len=MAX_ARRAY_LEN,
            max_ext_len=0,
        )
    except (ValueError, TypeError, msgpack.UnpackException) as exc:
        # ExtraData, FormatError, StackError and over-limit lengths all land here.
        raise ProtocolError(ErrorCode.MALFORMED, f"not one msgpack value ({type(exc).__name__})") from exc
    _check_depth(value)
    return value


def _check_depth(value: Any) -> None:
    """Level by level, without recursion (a recursive walk could itself be driven into
    RecursionError).

    msgpack yields only dicts and lists as containers. Each level's children are typed in one
    C-level pass, and only a level that holds containers is walked in Python: a trajectory's
    rows of floats cost one pass over all their numbers, not one per row."""
    if type(value) is not dict and type(value) is not list:
        return
    level: list[Any] = [value]
    depth = 1  # of the containers in ``level``
    while True:
        children = list(chain.from_iterable(c.values() if type(c) is dict else c for c in level))
        kinds = set(map(type, children))
        if dict not in kinds and list not in kinds:
            return
        if depth >= MAX_NESTING:
            raise ProtocolError(ErrorCode.MALFORMED, f"nesting deeper than {MAX_NESTING}")
        level = [c for c in children if type(c) is dict or type(c) is list]
        depth += 1
