"""The codec and the ROUTER envelope: what any peer may send, and how replies route back."""

from __future__ import annotations

import msgpack
import pytest

from plansidecar.protocol import ErrorCode, ProtocolError, decode, encode, split_frames
from plansidecar.protocol.limits import MAX_NESTING


def test_round_trip_keeps_str_and_bytes_apart() -> None:
    message = {"endpoint": "ping", "blob": b"\x00\x01", "n": 3, "x": [1.5, None, True]}
    assert decode(encode(message)) == message


@pytest.mark.parametrize("body", [b"\xc1", b"\x92\x01", b"", b"\x81\xa1a\x01\x02"])
def test_bytes_that_are_not_exactly_one_msgpack_value_are_malformed(body: bytes) -> None:
    with pytest.raises(ProtocolError) as err:
        decode(body)
    assert err.value.code == ErrorCode.MALFORMED


def test_nesting_past_the_limit_is_malformed() -> None:
    value: object = 1
    for _ in range(MAX_NESTING + 1):
        value = [value]
    with pytest.raises(ProtocolError, match="nesting"):
        decode(msgpack.packb(value))


def test_nesting_at_the_limit_is_accepted() -> None:
    value: object = 1
    for _ in range(MAX_NESTING):
        value = [value]
    assert decode(msgpack.packb(value)) == value


def _deep(levels: int) -> object:
    value: object = 1.0
    for i in range(levels):
        value = {"k": value} if i % 2 else [value]
    return value


@pytest.mark.parametrize("extra", [0, 1])
def test_one_deep_branch_among_wide_rows_is_judged_by_its_own_depth(extra: int) -> None:
    # The check walks a level at a time: a deep branch must not hide among rows of numbers,
    # nor inherit their shallowness. The branch starts at depth 5: root map, data map, rows, row.
    rows: list[object] = [[0.5] * 8 for _ in range(50)]
    rows.insert(17, [0.5, _deep(MAX_NESTING - 4 + extra), {}])
    message = {"data": {"trajectory": rows, "empty": []}, "status": "ok"}
    body = msgpack.packb(message)
    if extra:
        with pytest.raises(ProtocolError, match="nesting"):
            decode(body)
    else:
        assert decode(body) == message


def test_oversized_body_is_refused_before_parsing() -> None:
    with pytest.raises(ProtocolError, match="exceeds"):
        decode(b"\x90" * 101, max_bytes=100)


def test_non_string_map_keys_are_malformed() -> None:
    with pytest.raises(ProtocolError):
        decode(msgpack.packb({1: 2}))


def test_req_peer_envelope_keeps_the_delimiter_for_the_reply() -> None:
    incoming = split_frames([b"id", b"", b"body"])
    assert incoming.body == b"body"
    assert incoming.envelope.reply(b"answer") == [b"id", b"", b"answer"]


def test_dealer_peer_without_delimiter_gets_a_reply_without_one() -> None:
    incoming = split_frames([b"id", b"body"])
    assert incoming.body == b"body"
    assert incoming.envelope.reply(b"answer") == [b"id", b"answer"]


@pytest.mark.parametrize("frames", [[b"id"], [b"id", b""], [b"id", b"a", b"b"], [b"id", b"", b"a", b"b"]])
def test_frames_without_exactly_one_body_still_route_a_reply(frames: list[bytes]) -> None:
    incoming = split_frames(frames)
    assert incoming.body is None
    assert incoming.envelope.identity == b"id"
