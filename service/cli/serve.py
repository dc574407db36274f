"""``plansidecar serve``: run the planning server.

Every option falls back to an environment variable, then to the built-in default, so the same
names work on the command line, in a container and in a systemd unit::

    PLANSIDECAR_HOST, PLANSIDECAR_PORT, PLANSIDECAR_ROBOT, PLANSIDECAR_URDF, PLANSIDECAR_SRDF,
    PLANSIDECAR_PACKAGE_DIRS (os.pathsep-separated), PLANSIDECAR_ROBOT_CONFIG, PLANSIDECAR_GROUP,
    PLANSIDECAR_WORKERS, PLANSIDECAR_API_TOKEN (or MOVEIT2_API_TOKEN), PLANSIDECAR_API_TOKEN_FILE,
    PLANSIDECAR_INSECURE, PLANSIDECAR_CURVE_SECRET_KEY, PLANSIDECAR_CURVE_SECRET_KEY_FILE,
    PLANSIDECAR_MAX_QUEUE, PLANSIDECAR_WORKER_LINGER_MS, PLANSIDECAR_MAX_MESSAGE_BYTES,
    PLANSIDECAR_DEFAULT_PLANNING_TIME, PLANSIDECAR_DEADLINE_MARGIN, PLANSIDECAR_SHUTDOWN_TIMEOUT,
    PLANSIDECAR_LOG_LEVEL
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from . import CliError

if TYPE_CHECKING:
    from ..server import ServerConfig

T = TypeVar("T")

TOKEN_ENV = ("PLANSIDECAR_API_TOKEN", "MOVEIT2_API_TOKEN")
"""Where a token is read from when --api-token is not given (the second for drop-in use)."""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "serve", help="run the planning server",
        description="Run the planning server (ZMQ ROUTER; endpoints plan, ping, reset). "
                    "Each option falls back to the environment variable shown, then to its default.")
    net = p.add_argument_group("network")
    net.add_argument("--host", help="interface to bind [PLANSIDECAR_HOST, default 127.0.0.1]")
    net.add_argument("--port", type=int, help="TCP port [PLANSIDECAR_PORT, default 5556]")
    net.add_argument("--api-token", help="require this token in every request "
                     "[PLANSIDECAR_API_TOKEN or MOVEIT2_API_TOKEN; prefer the env: argv is visible to ps]")
    net.add_argument("--api-token-file", help="read the token from this file [PLANSIDECAR_API_TOKEN_FILE]")
    net.add_argument("--insecure", action="store_true", default=None,
                     help="allow a non-loopback bind without a token [PLANSIDECAR_INSECURE=1]")
    net.add_argument("--curve-secret-key", metavar="KEY_OR_FILE",
                     help="encrypt every connection with ZMQ CURVE: a Z85 secret key or a key file from "
                          "'plansidecar keygen'; clients need the public key "
                          "[PLANSIDECAR_CURVE_SECRET_KEY, PLANSIDECAR_CURVE_SECRET_KEY_FILE; prefer a file]")
    robot = p.add_argument_group("robot")
    robot.add_argument("--robot", help="built-in robot name, or 'list' to show them [PLANSIDECAR_ROBOT, default panda]")
    robot.add_argument("--urdf", help="your own URDF (instead of --robot) [PLANSIDECAR_URDF]")
    robot.add_argument("--srdf", help="its SRDF [PLANSIDECAR_SRDF]")
    robot.add_argument("--package-dir", action="append", dest="package_dirs", metavar="DIR",
                       help="folder package:// URIs resolve against; repeatable [PLANSIDECAR_PACKAGE_DIRS]")
    robot.add_argument("--robot-config", help="YAML robot config (urdf, srdf, limits, aliases) [PLANSIDECAR_ROBOT_CONFIG]")
    robot.add_argument("--group", help="default planning group [PLANSIDECAR_GROUP, default: the robot's]")
    work = p.add_argument_group("workers and limits")
    work.add_argument("--workers", type=int, help="planning processes [PLANSIDECAR_WORKERS, default: CPU cores]")
    work.add_argument("--max-queue", type=int, help="plans waiting for a worker before 'overloaded' "
                      "[PLANSIDECAR_MAX_QUEUE, default 64]")
    work.add_argument("--worker-linger", type=float, metavar="MS",
                      help="after answering, a worker polls for its next job this long before sleeping; "
                           "0 on CPU-metered hosts [PLANSIDECAR_WORKER_LINGER_MS, default 2]")
    work.add_argument("--realtime-priority", type=int, metavar="N",
                      help="run the event loop and ZMQ I/O threads SCHED_RR at priority N (1-99), so ping and "
                           "replies never wait for a core behind busy workers; needs CAP_SYS_NICE or "
                           "RLIMIT_RTPRIO >= N [PLANSIDECAR_REALTIME_PRIORITY, default 0: off]")
    work.add_argument("--preempt-tick", type=float, metavar="MS",
                      help="while the plans in flight fill every CPU, wake a SCHED_FIFO thread on each every MS ms, so threads of other "
                           "processes (agents, health probes) woken behind a busy worker get the core without "
                           "waiting for the kernel's tick (4 ms at 250 Hz); needs CAP_SYS_NICE or RLIMIT_RTPRIO >= 1 "
                           "[PLANSIDECAR_PREEMPT_TICK_MS, default 0: off]")
    work.add_argument("--max-message-bytes", type=int, help="largest request accepted (ZMQ_MAXMSGSIZE) "
                      "[PLANSIDECAR_MAX_MESSAGE_BYTES, default 8 MiB]")
    work.add_argument("--default-planning-time", type=float, metavar="SECONDS",
                      help="budget of a plan without allowed_planning_time [PLANSIDECAR_DEFAULT_PLANNING_TIME, default 5]")
    work.add_argument("--deadline-margin", type=float, metavar="SECONDS",
                      help="added to the budget before a plan is answered timed_out "
                           "[PLANSIDECAR_DEADLINE_MARGIN, default 3]")
    work.add_argument("--shutdown-timeout", type=float, metavar="SECONDS",
                      help="on SIGTERM, wait this long for in-flight plans [PLANSIDECAR_SHUTDOWN_TIMEOUT, default 30]")
    p.add_argument("--log-level", help="DEBUG, INFO, WARNING, ERROR [PLANSIDECAR_LOG_LEVEL, default INFO]")
    p.set_defaults(run=run)


def _pick(value: T | None, env: str, convert: Callable[[str], T], default: T) -> T:
    if value is not None:
        return value
    raw = os.environ.get(env)
    if raw is None or raw == "":
        return default
    try:
        return convert(raw)
    except ValueError as exc:
        raise CliError(f"{env}={raw!r}: {exc}") from exc


def _flag(raw: str) -> bool:
    lowered = raw.strip().lower()
    if lowered in ("1", "true", "yes", "on"):
        return True
    if lowered in ("0", "false", "no", "off"):
        return False
    raise ValueError("expected 1/0, true/false, yes/no or on/off")


def _token(args: argparse.Namespace) -> str | None:
    return token_from(args.api_token, args.api_token_file)


def token_from(token: str | None, token_file: str | None) -> str | None:
    """The api token: given, else read from a file (option, then PLANSIDECAR_API_TOKEN_FILE), else env."""
    if token:
        return token
    path = token_file or os.environ.get("PLANSIDECAR_API_TOKEN_FILE")
    if path:
        try:
            token = Path(path).read_text().strip()
        except OSError as exc:
            raise CliError(f"cannot read the api token file: {exc.strerror}") from exc
        if not token:
            raise CliError(f"the api token file {path} is empty")
        return token
    for name in TOKEN_ENV:
        if os.environ.get(name):
            return os.environ[name]
    return None


CURVE_SECRET_ENV = ("PLANSIDECAR_CURVE_SECRET_KEY", "PLANSIDECAR_CURVE_SECRET_KEY_FILE")


def curve_secret_key(args: argparse.Namespace) -> str | None:
    """The server's CURVE secret key (Z85) from the option or the environment; None: plaintext."""
    from .keygen import read_key

    value = getattr(args, "curve_secret_key", None)
    if value:
        return read_key(value, "--curve-secret-key", secret=True)
    if os.environ.get(CURVE_SECRET_ENV[1]):
        return read_key(os.environ[CURVE_SECRET_ENV[1]], CURVE_SECRET_ENV[1], secret=True)
    if os.environ.get(CURVE_SECRET_ENV[0]):
        return read_key(os.environ[CURVE_SECRET_ENV[0]], CURVE_SECRET_ENV[0], secret=True)
    return None


def config_from_args(args: argparse.Namespace) -> ServerConfig:
    """The ServerConfig the options and environment describe (ServerConfig's defaults for the rest)."""
    from ..planning.api import RobotSpec
    from ..server import ServerConfig

    defaults = ServerConfig()
    package_dirs = args.package_dirs or [d for d in os.environ.get("PLANSIDECAR_PACKAGE_DIRS", "").split(os.pathsep) if d]
    spec = RobotSpec(
        name=_pick(args.robot, "PLANSIDECAR_ROBOT", str, "panda"),
        urdf=_pick(args.urdf, "PLANSIDECAR_URDF", str, None),
        srdf=_pick(args.srdf, "PLANSIDECAR_SRDF", str, None),
        package_dirs=tuple(package_dirs),
        config=_pick(args.robot_config, "PLANSIDECAR_ROBOT_CONFIG", str, None),
        default_group=_pick(args.group, "PLANSIDECAR_GROUP", str, None),
    )
    return ServerConfig(
        host=_pick(args.host, "PLANSIDECAR_HOST", str, defaults.host),
        port=_pick(args.port, "PLANSIDECAR_PORT", int, defaults.port),
        robot=spec,
        workers=_pick(args.workers, "PLANSIDECAR_WORKERS", int, defaults.workers),
        api_token=_token(args),
        insecure=_pick(args.insecure, "PLANSIDECAR_INSECURE", _flag, defaults.insecure),
        curve_secret_key=curve_secret_key(args),
        max_queue=_pick(args.max_queue, "PLANSIDECAR_MAX_QUEUE", int, defaults.max_queue),
        worker_linger_ms=_pick(args.worker_linger, "PLANSIDECAR_WORKER_LINGER_MS", float, defaults.worker_linger_ms),
        realtime_priority=_pick(args.realtime_priority, "PLANSIDECAR_REALTIME_PRIORITY", int,
                                defaults.realtime_priority),
        preempt_tick_ms=_pick(args.preempt_tick, "PLANSIDECAR_PREEMPT_TICK_MS", float, defaults.preempt_tick_ms),
        max_message_bytes=_pick(args.max_message_bytes, "PLANSIDECAR_MAX_MESSAGE_BYTES", int, defaults.max_message_bytes),
        default_planning_time_s=_pick(args.default_planning_time, "PLANSIDECAR_DEFAULT_PLANNING_TIME", float,
                                      defaults.default_planning_time_s),
        deadline_margin_s=_pick(args.deadline_margin, "PLANSIDECAR_DEADLINE_MARGIN", float, defaults.deadline_margin_s),
        shutdown_timeout_s=_pick(args.shutdown_timeout, "PLANSIDECAR_SHUTDOWN_TIMEOUT", float, defaults.shutdown_timeout_s),
        log_level=_pick(args.log_level, "PLANSIDECAR_LOG_LEVEL", str, defaults.log_level).upper(),
    )


def list_robots() -> int:
    from ..planning import RobotSpec, builtin_robot_names, describe

    for name in builtin_robot_names():
        try:
            info = describe(RobotSpec(name))
        except Exception as exc:  # noqa: BLE001 - one broken entry should not hide the others
            print(f"{name}: cannot load ({type(exc).__name__}: {exc})")
            continue
        groups = ", ".join(g.name + (f" (alias {', '.join(g.aliases)})" if g.aliases else "") for g in info.groups)
        print(f"{name}: default group {info.default_group}; groups {groups}")
    return 0


def run(args: argparse.Namespace) -> int:
    if (args.robot or os.environ.get("PLANSIDECAR_ROBOT")) == "list" and not (args.urdf or args.robot_config):
        return list_robots()
    from ..server import ConfigError, Server, event_loop, log

    config = config_from_args(args)
    if config.log_level not in ("DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL"):
        raise CliError(f"unknown log level {config.log_level!r}")
    try:
        config.validate()
    except ConfigError as exc:
        raise CliError(str(exc)) from exc
    log.setup(config.log_level)

    async def main() -> int:
        return await Server(config).serve()

    return event_loop.run(main())
