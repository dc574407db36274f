"""Reading the start state out of an observation (the rules; the server-backed test is elsewhere)."""

from __future__ import annotations

import numpy as np
import pytest

from plansidecar.client.observation import joint_state_from_observation


@pytest.mark.parametrize("state", [[0.1, 0.2], (0.1, 0.2), np.array([0.1, 0.2]), np.array([0.1, 0.2], np.float32)])
def test_observation_state_list_tuple_or_array_is_the_start_state(state: object) -> None:
    assert joint_state_from_observation({"observation.state": state, "j1": 9.0}) == pytest.approx([0.1, 0.2])


def test_per_joint_scalars_are_read_in_order_skipping_velocity_companions() -> None:
    observation = {"j1": 0.1, "j1.vel": 5.0, "j2": np.float64(0.2), "j2.vel": 6.0, "flag": True, "image": [1, 2]}
    assert joint_state_from_observation(observation) == [0.1, 0.2]


def test_a_velocity_key_without_its_position_key_is_kept() -> None:
    assert joint_state_from_observation({"x.vel": 0.3, "j1": 0.1}) == [0.3, 0.1]


def test_declared_robot_state_keys_choose_and_order_the_scalars() -> None:
    observation = {"j1": 0.1, "j2": 0.2, "other": 7.0}
    assert joint_state_from_observation(observation, ["j2", "j1"]) == [0.2, 0.1]


def test_declared_keys_missing_from_the_observation_fall_back_to_its_scalars() -> None:
    assert joint_state_from_observation({"j1": 0.1, "j1.vel": 1.0}, ["j1", "j9"]) == [0.1]


def test_no_state_at_all_is_none() -> None:
    assert joint_state_from_observation({"observation.images.wrist": np.zeros((2, 2))}) is None
    assert joint_state_from_observation({"observation.state": []}) is None


def test_an_unreadable_state_raises_for_the_policy_to_degrade() -> None:
    with pytest.raises(TypeError):
        joint_state_from_observation({"observation.state": "0.1,0.2"})
    with pytest.raises((TypeError, ValueError)):
        joint_state_from_observation({"observation.state": [0.1, "x"]})
