"""The trajectory file format that `plan -o` writes and `plot` / `view` read."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_samples import PANDA_ARM, smooth_panda_motion

from plansidecar.service.tools.trajectory_file import (
    FORMAT,
    TrajectoryFileError,
    limits_for,
    load,
    save,
)


def test_json_file_is_the_plan_reply_plus_robot_limits_and_world(tmp_path: Path) -> None:
    traj = smooth_panda_motion()
    traj.reply["request_id"] = 7
    body = json.loads(save(tmp_path / "t.json", traj).read_text())
    assert body["format"] == FORMAT
    assert body["trajectory"] == traj.rows and body["joint_names"] == PANDA_ARM
    assert body["status"] == "success" and body["timings"] == {"planning_s": 0.01}
    assert body["robot"]["name"] == "panda" and body["group"] == "arm"
    assert body["limits"]["velocity"] == [2.175] * 7
    assert body["world_update"]["collision_objects"][0]["id"] == "table"
    assert "request_id" not in body  # a correlation id of one exchange is not part of the plan


def test_json_round_trip_keeps_rows_limits_and_extra_reply_keys(tmp_path: Path) -> None:
    traj = smooth_panda_motion()
    traj.reply["planner"] = "RRTConnect"
    back = load(save(tmp_path / "t.json", traj))
    assert back.rows == traj.rows and back.joint_names == PANDA_ARM
    assert back.limits.position == traj.limits.position and back.limits.acceleration == [5.0] * 7
    assert back.reply["planner"] == "RRTConnect" and back.group == "arm"


def test_csv_holds_a_header_and_the_rows(tmp_path: Path) -> None:
    traj = smooth_panda_motion(rows=5)
    path = save(tmp_path / "t.csv", traj)
    lines = path.read_text().splitlines()
    assert lines[0] == "t," + ",".join(PANDA_ARM) and len(lines) == 6
    back = load(path)
    assert back.joint_names == PANDA_ARM
    assert back.rows == traj.rows  # repr() of a float reads back exactly


def test_an_unknown_suffix_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryFileError, match="use .json or .csv"):
        save(tmp_path / "t.yaml", smooth_panda_motion())


@pytest.mark.parametrize(("content", "problem"), [
    ("{not json", "not JSON"),
    ('{"status": "success"}', "not a trajectory file"),
    ('{"trajectory": [[0, 1], [0, 2]], "joint_names": ["a"]}', "does not increase"),
    ('{"trajectory": [[0, 1, 2]], "joint_names": ["a"]}', "row 0 must hold t and 1 joint values"),
    ('{"trajectory": [[0, "x"]], "joint_names": ["a"]}', "not a finite number"),
])
def test_a_broken_file_names_its_problem(tmp_path: Path, content: str, problem: str) -> None:
    path = tmp_path / "t.json"
    path.write_text(content)
    with pytest.raises(TrajectoryFileError, match=problem):
        load(path)


def test_limits_for_picks_the_trajectory_columns_out_of_model_order() -> None:
    limits = limits_for(["b", "a"], ["a", "b", "c"], position=[(0, 1), (2, 3), (4, 5)],
                        velocity=[1.0, 2.0, 3.0], acceleration=[])
    assert limits.position == [(2.0, 3.0), (0.0, 1.0)]
    assert limits.velocity == [2.0, 1.0]
    assert limits.acceleration is None
