"""`plansidecar robots`: what an agent author needs to write a goal (groups, joint names, limits)."""

from __future__ import annotations

import json

import pytest

from plansidecar.service.cli import main


def test_robots_lists_every_built_in_with_its_groups_and_joints(capsys: pytest.CaptureFixture) -> None:
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for robot in ("panda:", "ur5:", "xarm7:"):
        assert robot in out
    assert "group arm (default): 7 joints, tip panda_hand_tcp" in out
    assert "panda_joint1 panda_joint2" in out


def test_robots_with_a_name_prints_each_joints_limits_and_home(capsys: pytest.CaptureFixture) -> None:
    assert main(["robots", "--robot", "panda"]) == 0
    out = capsys.readouterr().out
    row = next(line.split() for line in out.splitlines() if line.strip().startswith("panda_joint4"))
    lower, upper, velocity, accel, home = map(float, row[1:])
    assert (lower, upper) == (-3.0718, -0.0698)
    assert velocity == 2.175 and accel == 6.25 and lower <= home <= upper
    assert "ur5" not in out


def test_robots_json_is_the_robot_description(capsys: pytest.CaptureFixture) -> None:
    assert main(["robots", "--robot", "ur5", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["name"] == "ur5" and info["default_group"] == "manipulator"
    assert len(info["joint_names"]) == len(info["position_limits"]) == len(info["velocity_limits"]) == 6


def test_an_unknown_robot_is_one_line_listing_the_built_ins(capsys: pytest.CaptureFixture) -> None:
    assert main(["robots", "--robot", "pnada"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip()
    assert "\n" not in err and err.startswith("plansidecar robots: unknown robot 'pnada'") and "panda" in err


def test_a_missing_urdf_names_the_file(tmp_path, capsys: pytest.CaptureFixture) -> None:
    assert main(["robots", "--urdf", str(tmp_path / "arm.urdf")]) == 2
    assert "arm.urdf" in capsys.readouterr().err
