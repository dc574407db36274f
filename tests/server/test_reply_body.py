"""A reply packed in the worker reaches the peer exactly as the server would have packed it."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from plansidecar.protocol import decode
from plansidecar.service.server.reply_body import pack_reply, plain, with_request_id


@pytest.mark.parametrize("entries", [0, 1, 14, 15, 16, 70_000])
@pytest.mark.parametrize("request_id", ["r-1", 7, None, "x" * 300])
def test_request_id_is_added_to_maps_of_every_header_size(entries: int, request_id: object) -> None:
    reply = {f"k{i}": i for i in range(entries)}
    assert decode(with_request_id(pack_reply(reply), request_id), 1 << 30) == {**reply, "request_id": request_id}


def test_numpy_values_pack_as_the_plain_values_they_stand_for() -> None:
    reply = {"success": np.bool_(True), "trajectory": np.arange(6.0).reshape(2, 3), "n": np.int64(3),
             "t": np.float32(0.5), "pair": (1, 2), "timings": {"plan_s": np.float64(0.25)}}
    assert msgpack.unpackb(pack_reply(reply)) == plain(reply)


def test_a_request_id_from_the_core_is_not_sent_twice() -> None:
    assert decode(with_request_id(pack_reply({"request_id": "core", "a": 1}), "peer")) == {"a": 1, "request_id": "peer"}


def test_a_body_that_is_not_a_map_is_refused() -> None:
    with pytest.raises(ValueError):
        with_request_id(msgpack.packb([1, 2]), "r")


def test_a_value_that_is_not_a_wire_value_fails_in_the_worker_rather_than_arriving_as_a_string() -> None:
    with pytest.raises(TypeError, match="object is not a wire value"):
        pack_reply({"success": True, "trajectory": [object()]})
