"""Plan replies travel from the worker already packed; the server only adds ``request_id``.

A trajectory reply is hundreds of floats. Converting it to plain values, pickling it to the
server, unpickling and re-packing it there cost about a millisecond per plan and, worse, ran
on the event loop. So the worker packs the wire map once and the server splices the
``request_id`` pair in front of the map's entries (msgpack maps are a count then key/value
pairs, so this is exact without decoding the rest).
"""

from __future__ import annotations

import struct
from typing import Any

import msgpack


def pack_reply(reply: dict[str, Any]) -> bytes:
    """``reply`` as a msgpack map, numpy arrays and scalars as lists and numbers (no request_id)."""
    return msgpack.packb({str(k): v for k, v in reply.items() if k != "request_id"},
                         use_bin_type=True, default=plain)


def with_request_id(body: bytes, request_id: Any) -> bytes:
    """``body`` (a packed map without ``request_id``) with ``request_id`` added."""
    first = body[0]
    if 0x80 <= first <= 0x8F:
        count, rest = first & 0x0F, body[1:]
    elif first == 0xDE:
        count, rest = struct.unpack_from("!H", body, 1)[0], body[3:]
    elif first == 0xDF:
        count, rest = struct.unpack_from("!I", body, 1)[0], body[5:]
    else:
        raise ValueError("reply body is not a msgpack map")
    count += 1
    if count <= 0x0F:
        header = bytes([0x80 | count])
    elif count <= 0xFFFF:
        header = b"\xde" + struct.pack("!H", count)
    else:
        header = b"\xdf" + struct.pack("!I", count)
    return header + msgpack.packb("request_id") + msgpack.packb(request_id, use_bin_type=True) + rest


def plain(value: Any) -> Any:
    """Plain values for the wire and for the server process, which must not unpickle numpy.

    Numpy arrays and scalars become lists and numbers; anything else that is not already plain
    raises TypeError, so a reply that cannot cross the wire fails in the worker (an
    ``internal_error`` with a logged traceback) instead of reaching a client as a string.
    """
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, str | bytes | bool | int | float) or value is None:
        return value
    if hasattr(value, "tolist"):
        return plain(value.tolist())
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not a wire value")
