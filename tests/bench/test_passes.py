"""The server's passes over the MBM problems, cut into the parts spread through mplib's run."""

from __future__ import annotations

import pytest

from bench.passes import run_in_segments, server_parts


def test_every_pass_covers_every_problem_once_in_order() -> None:
    problems = list(range(7))
    parts = server_parts(problems, passes=3, parts_per_pass=2)
    assert [p.pass_number for p in parts] == [1, 1, 2, 2, 3, 3]
    for k in (1, 2, 3):
        assert [q for p in parts if p.pass_number == k for q in p.problems] == problems
    assert [len(p.problems) for p in parts[:2]] == [4, 3]


def test_one_part_per_pass_is_the_whole_pass() -> None:
    parts = server_parts(["a", "b"], passes=2, parts_per_pass=1)
    assert [(p.pass_number, p.problems) for p in parts] == [(1, ["a", "b"]), (2, ["a", "b"])]


def test_more_parts_than_problems_gives_one_problem_per_part() -> None:
    parts = server_parts(["a", "b"], passes=1, parts_per_pass=5)
    assert [p.problems for p in parts] == [["a"], ["b"]]


@pytest.mark.parametrize(("passes", "parts_per_pass"), [(0, 1), (1, 0)])
def test_refuses_no_passes_or_no_parts(passes: int, parts_per_pass: int) -> None:
    with pytest.raises(ValueError):
        server_parts([1, 2], passes, parts_per_pass)


def _segments(items: list[int], segments: int) -> list[object]:
    calls: list[object] = []
    run_in_segments(items, segments, lambda chunk: calls.append(chunk), lambda: calls.append("between"))
    return calls


def test_mplib_segments_cover_every_problem_in_order_with_a_server_part_between_each() -> None:
    assert _segments(list(range(7)), 3) == [[0, 1, 2], "between", [3, 4, 5], "between", [6]]
    assert _segments([0, 1], 1) == [[0, 1]]


def test_fewer_problems_than_segments_leave_the_other_parts_for_later() -> None:
    # the driver runs the server parts not used between segments after mplib is done
    assert _segments([0, 1], 5) == [[0], "between", [1]]
    assert _segments([], 3) == []
