"""PlannerPolicy: the strands-robots ``MoveIt2Policy`` contract, served by plansidecar.

Code written for ``strands_robots.policies.moveit2.MoveIt2Policy`` works by changing only the
import::

    from plansidecar.client import PlannerPolicy as MoveIt2Policy
    from plansidecar.client import create_policy

Same constructor keywords, validation, start-state reading, reply handling and action keys;
the transport underneath is plansidecar's DEALER client (concurrent calls, timeouts that
recover, reconnection), driven on a private event loop so that both ``await get_actions``
on any loop and ``get_actions_sync`` from anywhere share one socket.
"""

from __future__ import annotations

import asyncio
import logging
import os
from collections.abc import Mapping, Sequence
from typing import Any

from plansidecar.protocol import ProtocolError
from plansidecar.protocol import fields as f

from .actions import actions_from_trajectory
from .endpoints import DEFAULT_HOST, DEFAULT_PORT, port_error, tcp_endpoint
from .errors import InvalidRequestError, PlanningError
from .observation import joint_state_from_observation
from .request_data import PLAN_OPTIONS, plain, plan_data
from .results import PlanResult
from .sync import PlannerClient
from .transport import check_timeout_ms

logger = logging.getLogger("plansidecar.client.policy")

TOKEN_ENV_VARS = ("MOVEIT2_API_TOKEN", "PLANSIDECAR_API_TOKEN")
"""Read in this order when no api_token is given (the first is MoveIt2Policy's)."""

PROVIDER_NAMES = ("moveit2", "moveit", "plansidecar")
URI_SCHEMES = ("zmq://", "tcp://")


def _check_joint_name_map(joint_name_map: Any) -> dict[str, str]:
    if joint_name_map is None:
        return {}
    if not isinstance(joint_name_map, Mapping):
        raise ValueError(
            "joint_name_map must be a dict of planner joint name -> action key, got "
            f"{type(joint_name_map).__name__}"
        )
    owner_of: dict[str, str] = {}
    for key, value in joint_name_map.items():
        for what, name in (("key", key), (f"[{key!r}]", value)):
            if not isinstance(name, str) or not f.NAME_PATTERN.match(name):
                raise ValueError(f"joint_name_map {what} {name!r} must match {f.NAME_PATTERN.pattern}")
        if value in owner_of:
            raise ValueError(
                f"joint_name_map maps both {owner_of[value]!r} and {key!r} to {value!r}; "
                "each planner joint needs a distinct action key"
            )
        owner_of[value] = key
    return dict(joint_name_map)


def _check_state_keys(keys: Any) -> list[str]:
    if isinstance(keys, str | bytes):
        raise ValueError(
            f"set_robot_state_keys: robot_state_keys must be a list of names, not a single string "
            f"({keys!r} would be read one name per character); wrap it in a list: [{keys!r}]"
        )
    if isinstance(keys, Mapping) or not isinstance(keys, Sequence):
        raise ValueError(f"set_robot_state_keys: robot_state_keys must be a list of names, got {type(keys).__name__}")
    names = list(keys)
    for i, name in enumerate(names):
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"set_robot_state_keys: robot_state_keys[{i}] must be a non-blank name, got {name!r}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"set_robot_state_keys: robot_state_keys repeats {repeated!r}")
    return names


class PlannerPolicy:
    """A strands-robots planner policy backed by a plansidecar server.

    Args:
        host: Server hostname or IP (default loopback).
        port: Server port, an int in [1, 65535].
        planning_group: Default planning group; a ``planning_group`` kwarg overrides it per call.
        timeout_ms: Bound on each request, a positive int of milliseconds.
        api_token: Sent with every request; falls back to ``MOVEIT2_API_TOKEN``, then
            ``PLANSIDECAR_API_TOKEN``. A warning is logged when it would travel to a
            non-loopback host (ZMQ sends it in plaintext).
        joint_name_map: ``{planner joint: action key}``, applied to the joint names a plan
            returns. Keys and values match ``^[A-Za-z][A-Za-z0-9_-]*$``; values are distinct.
        endpoints: Several ``tcp://host:port`` servers instead of host and port; requests are
            spread over them (plansidecar addition).
        server_public_key: The server's CURVE public key (Z85) for a server run with
            ``--curve-secret-key``; falls back to ``PLANSIDECAR_CURVE_SERVER_KEY``. Requests, the
            token and the scene then travel encrypted (plansidecar addition).
        **kwargs: Ignored (logged at debug), as the strands-robots Policy contract requires.
    """

    def __init__(
        self,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        planning_group: str = "arm",
        timeout_ms: int = 15_000,
        api_token: str | None = None,
        joint_name_map: dict[str, str] | None = None,
        endpoints: Sequence[str] | None = None,
        server_public_key: str | None = None,
        **kwargs: Any,
    ) -> None:
        if (problem := port_error(port)) is not None:
            raise ValueError(f"{type(self).__name__}: {problem}")
        self.timeout_ms = check_timeout_ms(timeout_ms)
        self.joint_name_map = _check_joint_name_map(joint_name_map)
        self.host = host
        self.port = port
        self.planning_group = planning_group
        self._robot_state_keys: list[str] = []
        token = api_token or next((os.environ[v] for v in TOKEN_ENV_VARS if os.environ.get(v)), None)
        curve = {"server_public_key": server_public_key or os.environ.get("PLANSIDECAR_CURVE_SERVER_KEY") or None}
        if endpoints is None:
            self._client = PlannerClient(tcp_endpoint(host, port), timeout_ms=self.timeout_ms, api_token=token, **curve)
        else:
            self._client = PlannerClient(endpoints=endpoints, timeout_ms=self.timeout_ms, api_token=token, **curve)
        if kwargs:
            logger.debug("%s ignoring unknown constructor kwargs: %s", type(self).__name__, sorted(kwargs))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(endpoints={list(self._client.endpoints)!r}, planning_group={self.planning_group!r})"

    @property
    def provider_name(self) -> str:
        return "moveit2"

    @property
    def requires_images(self) -> bool:
        return False

    @property
    def client(self) -> PlannerClient:
        """The blocking client underneath (ping, reset, plan with typed results)."""
        return self._client

    @property
    def robot_state_keys(self) -> list[str]:
        return list(self._robot_state_keys)

    def set_robot_state_keys(self, robot_state_keys: list[str]) -> None:
        """The action keys, in column order, for rows as wide as this list (see actions.py)."""
        self._robot_state_keys = _check_state_keys(robot_state_keys) if robot_state_keys else []

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode on the server (reseed, drop caches). Best-effort: never raises."""
        try:
            self._client.reset(None if seed is None else int(seed))
        except Exception as exc:  # noqa: BLE001 - reset is best-effort by contract
            logger.info("reset (seed=%r) was not accepted: %s; continuing without a server reset", seed, exc)

    async def get_actions(self, observation_dict: dict[str, Any], instruction: str, **kwargs: Any) -> list[dict[str, Any]]:
        """Plan to the goal in ``kwargs`` and return one action dict per trajectory row.

        Goal kwargs: ``target_joints`` ({joint: radians}) or ``target_pose``
        ([x, y, z, qw, qx, qy, qz], metres, base frame) - both: ``target_joints`` wins;
        ``world_update`` (a MoveIt-style scene diff); ``planning_group``. Planner options
        (allowed_planning_time, planner_id, max_velocity_scaling_factor, sample_dt, ...) are
        forwarded; any other kwarg is ignored. ``instruction`` is ignored.

        Raises:
            ValueError: no goal, or a goal or group that breaks protocol/ rules (nothing sent).
            RuntimeError: the plan failed, the server answered an error, or it reported success
                for a plan that commands nothing.
            TimeoutError: no reply within ``timeout_ms``.
        """
        data, goal = self._prepare(observation_dict, kwargs)
        future = self._client.submit(lambda c: c.request("plan", data))
        return self._actions(PlanResult.from_reply(await asyncio.wrap_future(future)), goal)

    def get_actions_sync(self, observation_dict: dict[str, Any], instruction: str, **kwargs: Any) -> list[dict[str, Any]]:
        """:meth:`get_actions`, blocking; works with or without a running event loop."""
        data, goal = self._prepare(observation_dict, kwargs)
        return self._actions(PlanResult.from_reply(self._client.request("plan", data)), goal)

    def close(self) -> None:
        """Release the socket and helper thread (also done at garbage collection)."""
        self._client.close()

    def __enter__(self) -> PlannerPolicy:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _prepare(self, observation: dict[str, Any], kwargs: Mapping[str, Any]) -> tuple[dict[str, Any], str]:
        """The validated ``plan`` data and a description of the goal for error messages."""
        target_pose = kwargs.get("target_pose")
        target_joints = kwargs.get("target_joints")
        planning_group = kwargs.get("planning_group", self.planning_group)
        if target_pose is None and target_joints is None:
            raise ValueError(
                f"{type(self).__name__}.get_actions needs target_pose=[x, y, z, qw, qx, qy, qz] or "
                "target_joints={joint: value}; the natural-language instruction is ignored by planners"
            )
        try:
            f.name(planning_group, "planning_group", f.GROUP_PATTERN)
            if target_pose is not None and target_joints is not None:
                f.target_pose(plain(target_pose))  # still a caller bug when it loses to target_joints
        except ProtocolError as exc:
            raise InvalidRequestError(exc.code, exc.detail) from None
        if target_joints is not None:
            target_pose = None  # MoveIt's setJointValueTarget precedence
        options = {k: kwargs[k] for k in PLAN_OPTIONS if k in kwargs}
        joint_state = self._start_state(observation)
        data = plan_data(joint_state, planning_group, target_pose, target_joints, kwargs.get("world_update"), options)
        goal = f"target_pose={target_pose!r}, target_joints={target_joints!r}, planning_group={planning_group!r}"
        return data, goal

    def _start_state(self, observation: Any) -> list[float] | None:
        if not isinstance(observation, Mapping):
            logger.warning("observation_dict is a %s, not a dict; the server will plan from its last known state",
                           type(observation).__name__)
            return None
        try:
            return joint_state_from_observation(observation, self._robot_state_keys)
        except (TypeError, ValueError) as exc:
            logger.warning("could not read a joint state from observation keys %s (%s); "
                           "the server will plan from its last known state", sorted(map(str, observation)), exc)
            return None

    def _actions(self, result: PlanResult, goal: str) -> list[dict[str, Any]]:
        if not result.success:
            raise PlanningError(f"planning failed: status={result.status!r}, {goal}", result.status, result)
        return actions_from_trajectory(result.trajectory, result.joint_names, self._robot_state_keys,
                                       self.joint_name_map)


def _host_port(address: str, uri: str) -> tuple[str, int]:
    address = address.rstrip("/")
    if address.startswith("["):
        host, _, rest = address[1:].partition("]")
        port_text = rest[1:] if rest.startswith(":") else ("" if not rest else None)
    else:
        host, sep, port_text = address.rpartition(":")
        if not sep:
            host, port_text = address, ""
    if not host or port_text is None or (port_text and not port_text.isdigit()):
        raise ValueError(f"create_policy: {uri!r} is not zmq://host:port")
    return host, int(port_text) if port_text else DEFAULT_PORT


def create_policy(provider: str = "plansidecar", **kwargs: Any) -> PlannerPolicy:
    """A :class:`PlannerPolicy` from a provider name or a server address.

    ``"moveit2"``, ``"moveit"`` and ``"plansidecar"`` pass ``kwargs`` to the constructor;
    ``"zmq://host:port"`` (or ``tcp://``) sets host and port, which explicit kwargs override.
    """
    if not isinstance(provider, str):
        raise ValueError(f"create_policy: provider must be a string, got {type(provider).__name__}")
    if provider.strip().lower() in PROVIDER_NAMES:
        return PlannerPolicy(**kwargs)
    for scheme in URI_SCHEMES:
        if provider.lower().startswith(scheme):
            host, port = _host_port(provider[len(scheme):], provider)
            return PlannerPolicy(**{"host": host, "port": port, **kwargs})
    raise ValueError(f"create_policy: unknown provider {provider!r}; expected one of "
                     f"{', '.join(PROVIDER_NAMES)} or zmq://host:port")
