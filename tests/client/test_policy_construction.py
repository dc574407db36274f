"""PlannerPolicy's constructor, properties and create_policy: the MoveIt2Policy contract."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import pytest
from client_peers import ScriptedPeer, echoing

from plansidecar.client import PlannerPolicy, create_policy

MakePolicy = Callable[..., PlannerPolicy]


def test_defaults_match_moveit2_policy(make_policy: MakePolicy) -> None:
    policy = make_policy()
    assert (policy.host, policy.port, policy.planning_group, policy.timeout_ms) == ("127.0.0.1", 5556, "arm", 15000)
    assert policy.joint_name_map == {}
    assert policy.client.endpoints == ("tcp://127.0.0.1:5556",)


@pytest.mark.parametrize("port", [0, 65536, -1, "5556", 5556.0, True, None])
def test_port_outside_1_to_65535_or_not_an_int_is_refused(make_policy: MakePolicy, port: object) -> None:
    with pytest.raises(ValueError, match="port"):
        make_policy(port=port)


@pytest.mark.parametrize("timeout_ms", [0, -5, 1.5, "100", True, float("inf"), 2**31])
def test_timeout_ms_that_is_not_a_positive_int_is_refused(make_policy: MakePolicy, timeout_ms: object) -> None:
    with pytest.raises(ValueError, match="timeout_ms"):
        make_policy(timeout_ms=timeout_ms)


def test_integral_timeout_ms_in_another_numeric_type_is_accepted(make_policy: MakePolicy) -> None:
    assert make_policy(timeout_ms=2500.0).timeout_ms == 2500


def test_unknown_constructor_kwargs_are_ignored_and_logged_at_debug(
    make_policy: MakePolicy, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.DEBUG, logger="plansidecar.client"):
        make_policy(pretrained_name_or_path="x", data_config="y")
    assert any("data_config" in r.getMessage() and r.levelno == logging.DEBUG for r in caplog.records)


@pytest.mark.parametrize(
    "joint_name_map",
    [
        ["panda_joint1"],
        {"panda joint1": "joint1"},
        {"panda_joint1": "joint 1"},
        {"1joint": "joint1"},
        {"panda_joint1": 3},
        {"panda_joint1": "joint1", "panda_joint2": "joint1"},
    ],
)
def test_joint_name_map_with_bad_names_or_repeated_values_is_refused(
    make_policy: MakePolicy, joint_name_map: object
) -> None:
    with pytest.raises(ValueError, match="joint_name_map"):
        make_policy(joint_name_map=joint_name_map)


def test_provider_name_is_moveit2_and_no_images_are_needed(make_policy: MakePolicy) -> None:
    policy = make_policy()
    assert policy.provider_name == "moveit2"
    assert policy.requires_images is False


def test_set_robot_state_keys_refuses_a_bare_string(make_policy: MakePolicy) -> None:
    with pytest.raises(ValueError, match="single string"):
        make_policy().set_robot_state_keys("joint1")


@pytest.mark.parametrize("keys", [["joint1", "joint1"], ["joint1", ""], ["joint1", 2], {"joint1": 0}])
def test_set_robot_state_keys_refuses_repeated_blank_or_non_string_names(make_policy: MakePolicy, keys: object) -> None:
    with pytest.raises(ValueError, match="robot_state_keys"):
        make_policy().set_robot_state_keys(keys)


def test_set_robot_state_keys_keeps_order_and_an_empty_list_clears(make_policy: MakePolicy) -> None:
    policy = make_policy()
    policy.set_robot_state_keys(("joint2", "joint1"))
    assert policy.robot_state_keys == ["joint2", "joint1"]
    policy.set_robot_state_keys([])
    assert policy.robot_state_keys == []


def test_api_token_is_sent_with_every_request(make_policy: MakePolicy, recorder: ScriptedPeer) -> None:
    policy = make_policy(port=recorder.port, api_token="s3cret", timeout_ms=2000)
    policy.client.ping()
    policy.reset(seed=3)
    assert [r.get("api_token") for r in recorder.requests] == ["s3cret", "s3cret"]


def test_api_token_falls_back_to_moveit2_env_then_plansidecar_env(
    make_policy: MakePolicy, recorder: ScriptedPeer, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PLANSIDECAR_API_TOKEN", "from-plansidecar")
    make_policy(port=recorder.port, timeout_ms=2000).client.ping()
    monkeypatch.setenv("MOVEIT2_API_TOKEN", "from-moveit2")
    make_policy(port=recorder.port, timeout_ms=2000).client.ping()
    make_policy(port=recorder.port, timeout_ms=2000, api_token="explicit").client.ping()
    assert [r.get("api_token") for r in recorder.requests] == ["from-plansidecar", "from-moveit2", "explicit"]


def test_no_token_anywhere_sends_no_api_token_field(
    make_policy: MakePolicy, recorder: ScriptedPeer, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("MOVEIT2_API_TOKEN", raising=False)
    monkeypatch.delenv("PLANSIDECAR_API_TOKEN", raising=False)
    make_policy(port=recorder.port, timeout_ms=2000).client.ping()
    assert "api_token" not in recorder.requests[0]


def test_token_for_a_non_loopback_host_logs_a_warning_without_the_token(
    make_policy: MakePolicy, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="plansidecar.client"):
        make_policy(host="10.1.2.3", api_token="s3cret")
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("plaintext" in m and "10.1.2.3" in m for m in warnings)
    assert not any("s3cret" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost", "::1", "127.0.0.2"])
def test_token_for_a_loopback_host_logs_no_warning(
    make_policy: MakePolicy, caplog: pytest.LogCaptureFixture, host: str
) -> None:
    with caplog.at_level(logging.WARNING, logger="plansidecar.client"):
        make_policy(host=host, api_token="s3cret")
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]


def test_reset_is_best_effort_when_no_server_answers(make_policy: MakePolicy, caplog: pytest.LogCaptureFixture) -> None:
    policy = make_policy(port=1, timeout_ms=200)
    with caplog.at_level(logging.INFO, logger="plansidecar.client"):
        policy.reset(seed=7)  # must not raise
    assert any("reset" in r.getMessage() for r in caplog.records)


def test_reset_forwards_the_seed_in_the_strands_robots_shape(make_policy: MakePolicy, recorder: ScriptedPeer) -> None:
    policy = make_policy(port=recorder.port, timeout_ms=2000)
    policy.reset(seed=11)
    policy.reset()
    assert [(r["endpoint"], r["data"]) for r in recorder.requests] == [
        ("reset", {"options": {"seed": 11}}), ("reset", {})]


@pytest.mark.parametrize("name", ["moveit2", "moveit", "plansidecar", "MoveIt2"])
def test_create_policy_accepts_the_provider_names(name: str) -> None:
    with create_policy(name, port=5599, planning_group="panda_arm") as policy:
        assert isinstance(policy, PlannerPolicy)
        assert (policy.port, policy.planning_group) == (5599, "panda_arm")


@pytest.mark.parametrize(
    ("uri", "host", "port"),
    [("zmq://127.0.0.1:5601", "127.0.0.1", 5601), ("zmq://localhost", "localhost", 5556),
     ("zmq://[::1]:5602", "::1", 5602), ("tcp://127.0.0.1:5603/", "127.0.0.1", 5603)],
)
def test_create_policy_reads_host_and_port_from_a_zmq_uri(uri: str, host: str, port: int) -> None:
    with create_policy(uri, planning_group="arm") as policy:
        assert (policy.host, policy.port) == (host, port)


def test_create_policy_explicit_kwargs_override_the_uri() -> None:
    with create_policy("zmq://127.0.0.1:5601", port=5700) as policy:
        assert policy.port == 5700


@pytest.mark.parametrize("provider", ["groot", "zmq://host:notaport", "zmq://:5556", 3])
def test_create_policy_refuses_unknown_providers_and_bad_uris(provider: object) -> None:
    with pytest.raises(ValueError):
        create_policy(provider)


@pytest.mark.parametrize("host", ["", "tcp://127.0.0.1", "host/path", "host:5556", 3])
def test_a_host_that_is_not_a_bare_hostname_or_ip_is_refused(make_policy: MakePolicy, host: object) -> None:
    with pytest.raises(ValueError, match="host"):
        make_policy(host=host)


def test_endpoints_keyword_spreads_the_policy_over_several_servers(make_policy: MakePolicy) -> None:
    with ScriptedPeer(echoing({"status": "ok"})) as a, ScriptedPeer(echoing({"status": "ok"})) as b:
        policy = make_policy(endpoints=[a.endpoint, b.endpoint], timeout_ms=3000)
        policy.client.ping()
        time.sleep(0.2)  # let both connections complete before counting the round-robin
        for _ in range(6):
            policy.client.ping()
        assert a.requests and b.requests
