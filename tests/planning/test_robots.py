"""Robots load with the groups, aliases, limits and home states agents rely on."""

from __future__ import annotations

import pytest
from planning_support import DATA, MBM_PANDA

from plansidecar.service.planning import RobotSpec, RobotSpecError, builtin_robot_names, describe


def test_every_builtin_robot_loads_with_an_arm_group_inside_its_limits():
    for name in builtin_robot_names():
        info = describe(RobotSpec(name))
        group = info.group(None)
        assert group is not None and len(group.joint_names) >= 5, name
        assert info.group("arm") is group or info.group("manipulator") is group, name
        for value, (lo, hi) in zip(info.home, info.position_limits, strict=True):
            assert lo <= value <= hi, name
        assert all(a > 0 for a in info.acceleration_limits), name


def test_builtins_include_the_issue_robots():
    assert {"panda", "ur3", "ur5", "ur10", "xarm7", "so101", "z1", "kinova"} <= set(builtin_robot_names())


def test_panda_answers_to_arm_and_panda_arm():
    info = describe(RobotSpec("panda"))
    assert info.group("arm").joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert info.group("panda_arm") is info.group("arm")
    assert info.default_group == "arm"


def test_ur_answers_to_manipulator_and_arm():
    info = describe(RobotSpec("ur5"))
    assert info.group("manipulator") is info.group("arm")
    assert info.group("manipulator").tip_link == "tool0"


def test_so101_model_has_six_joints_so_a_six_value_state_is_a_full_state():
    assert len(describe(RobotSpec("so101")).joint_names) == 6


def test_custom_urdf_srdf_uses_the_srdf_group_and_ready_state():
    info = describe(MBM_PANDA)
    assert info.default_group == "panda_arm"
    assert info.home == pytest.approx((0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785))


def test_yaml_config_sets_aliases_and_acceleration_limits(tmp_path):
    (tmp_path / "robot.yaml").write_text(
        f"urdf: {DATA / 'mbm_panda' / 'panda.urdf'}\nsrdf: {DATA / 'mbm_panda' / 'panda.srdf'}\n"
        f"package_dirs: [{DATA / 'mbm_panda'}]\ngroup_aliases: {{panda_arm: [my_arm]}}\n"
        "acceleration_limits: {panda_joint1: 1.25}\n")
    info = describe(RobotSpec(None, config=str(tmp_path / "robot.yaml")))
    assert info.group("my_arm").name == "panda_arm"
    assert info.acceleration_limits[0] == 1.25
    assert info.acceleration_limits[1] == pytest.approx(2 * info.velocity_limits[1])


def test_unknown_robot_is_a_spec_error_naming_the_builtins():
    with pytest.raises(RobotSpecError, match="panda"):
        describe(RobotSpec("no_such_robot"))


def test_missing_urdf_is_a_spec_error():
    with pytest.raises(RobotSpecError, match="does not exist"):
        describe(RobotSpec(None, urdf="/nonexistent/robot.urdf"))


def test_self_collision_pairs_are_computed_for_a_robot_without_srdf_entries():
    from planning_support import job

    from plansidecar.service.planning import load_core

    core = load_core(RobotSpec("ur3"))
    assert frozenset(("upper_arm_link", "forearm_link")) in core.robot.disabled_links
    assert core.robot.self_pairs, "non-adjacent links that can meet stay checked"
    out = core.plan(job(core, {"target_joints": {"shoulder_pan_joint": 0.5}}))
    assert out.reply["success"], out.reply["status"]
