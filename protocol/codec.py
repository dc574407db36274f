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

    msgpack yields only dicts and lists as containers. Each level's children are gathered and
    typed in C-level passes (lists by ``chain``, maps by ``map(dict.values)``), and only a level
    that holds containers is sorted in Python: a trajectory's rows of floats cost two passes over
    all their numbers, not one Python step per row."""
    kind = type(value)
    if kind is not dict and kind is not list:
        return
    lists: list[Any] = [value] if kind is list else []
    maps: list[Any] = [value] if kind is dict else []
    depth = 1  # of the containers in ``lists`` and ``maps``
    while True:
        children = list(chain.from_iterable(lists))
        children += chain.from_iterable(map(dict.values, maps))
        kinds = set(map(type, children))
        has_list, has_dict = list in kinds, dict in kinds
        if not has_list and not has_dict:
            return
        if depth >= MAX_NESTING:
            raise ProtocolError(ErrorCode.MALFORMED, f"nesting deeper than {MAX_NESTING}")
        lists = [c for c in children if type(c) is list] if has_list else []
        maps = [c for c in children if type(c) is dict] if has_dict else []
        depth += 1
