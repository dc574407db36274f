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
