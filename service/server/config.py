"""What the operator chose for one server: address, robot, pool size, limits, auth."""

from __future__ import annotations

import ipaddress
import os
from dataclasses import dataclass, field

from plansidecar.protocol.limits import MAX_MESSAGE_BYTES, MAX_PLANNING_TIME_S

from ..planning.api import RobotSpec
from .preempt_tick import MAX_PERIOD_MS as MAX_TICK_MS
from .preempt_tick import MIN_PERIOD_MS as MIN_TICK_MS
from .realtime import MAX_PRIORITY as MAX_REALTIME_PRIORITY

MAX_WORKER_LINGER_MS = 50.0
"""Past this a lingering worker is just burning a core."""


class ConfigError(ValueError):
    """A configuration the server refuses to start with (printed as one line)."""


@dataclass(frozen=True, slots=True)
class ServerConfig:
    host: str = "127.0.0.1"
    """Interface to bind; loopback unless the operator says otherwise."""
    port: int = 5556
    robot: RobotSpec = field(default_factory=RobotSpec)
    workers: int | None = None
    """Worker processes; None: one per CPU core."""
    api_token: str | None = field(default=None, repr=False)
    """Every request must carry it when set. Never logged (kept out of repr)."""
    insecure: bool = False
    """Allow a non-loopback bind without a token."""
    curve_secret_key: str | None = field(default=None, repr=False)
    """Z85 CURVE secret key: when set, every connection is encrypted (ZMQ CURVE) and only
    clients holding the matching public key get through. Never logged (kept out of repr)."""
    max_queue: int = 64
    """Plan requests waiting for a worker; one more is refused with ``overloaded`` at once."""
    worker_linger_ms: float = 2.0
    """After answering, a worker polls its pipe this long before it sleeps (0: sleeps at once).

    Agents plan in loops, and a sleeping worker's next job waits for its wake-up: on this
    2-core VM (no guest halt polling) 2 ms gave one client -0.4 ms per plan, two clients
    -1.9 ms, and 8 clients +11 % throughput (bench/RESULTS.md, session 6). The cost is at
    most this much CPU per plan, and only when no job follows; set 0 on CPU-metered hosts."""
    realtime_priority: int = 0
    """SCHED_RR priority of the event loop and ZMQ I/O threads (0: the default policy).

    Ping and replies then never wait for a core behind busy workers: worst-level bench ping p99
    3.97-5.31 ms against 5.91-7.55 ms in three alternating runs (bench/RESULTS.md, session 7).
    Needs CAP_SYS_NICE or RLIMIT_RTPRIO; the server refuses to start without it."""
    preempt_tick_ms: float = 0.0
    """While the plans in flight fill every CPU, a SCHED_FIFO thread on each wakes this often (0: off).

    A woken thread of another process (an agent, a health probe) otherwise often waits behind
    a worker for the kernel's next tick, 4 ms apart at 250 Hz: bench ping p99 at 2 and 8 clients
    2.05-2.76 ms with a 1 ms tick against 3.39-5.45 ms without (bench/RESULTS.md, session 16).
    Needs CAP_SYS_NICE or RLIMIT_RTPRIO >= 1; the server refuses to start without it."""
    max_message_bytes: int = MAX_MESSAGE_BYTES
    """ZMQ_MAXMSGSIZE: ZMQ drops (and disconnects) a peer sending a larger frame."""
    default_planning_time_s: float = 5.0
    """Planning budget for a request without ``allowed_planning_time``."""
    max_planning_time_s: float = MAX_PLANNING_TIME_S
    """Cap on any request's planning budget."""
    deadline_margin_s: float = 3.0
    """Added to the planning budget for setup and time parameterization; past it: ``timed_out``."""
    shutdown_timeout_s: float = 30.0
    """On SIGTERM, how long in-flight requests may take before they get ``shutting_down``."""
    worker_start_timeout_s: float = 120.0
    """How long a worker may take to load the robot."""
    bad_token_limit: int = 10
    """Bad tokens accepted from one peer address per window before it gets ``rate_limited``."""
    bad_token_window_s: float = 10.0
    log_level: str = "INFO"

    @property
    def endpoint(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"tcp://{host}:{self.port}"

    @property
    def ipv6(self) -> bool:
        return ":" in self.host

    @property
    def worker_count(self) -> int:
        return self.workers if self.workers is not None else (os.cpu_count() or 1)

    @property
    def loopback(self) -> bool:
        if self.host == "localhost":
            return True
        try:
            return ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            return False  # a hostname or interface name: assume it is reachable from outside

    def validate(self) -> None:
        """Raise ConfigError for a configuration that must not run."""
        if not 0 < self.port < 65536:
            raise ConfigError(f"port {self.port} outside 1..65535")
        if self.worker_count < 1:
            raise ConfigError("--workers must be at least 1")
        if self.max_queue < 0:
            raise ConfigError("--max-queue must be >= 0")
        if not 0 <= self.worker_linger_ms <= MAX_WORKER_LINGER_MS:
            raise ConfigError(f"--worker-linger must be in [0, {MAX_WORKER_LINGER_MS:g}] ms")
        if not 0 <= self.realtime_priority <= MAX_REALTIME_PRIORITY:
            raise ConfigError(f"--realtime-priority must be in [0, {MAX_REALTIME_PRIORITY}] (0: off)")
        if self.preempt_tick_ms and not MIN_TICK_MS <= self.preempt_tick_ms <= MAX_TICK_MS:
            raise ConfigError(f"--preempt-tick must be 0 (off) or in [{MIN_TICK_MS:g}, {MAX_TICK_MS:g}] ms")
        if self.max_message_bytes < 1024:
            raise ConfigError("--max-message-bytes must be at least 1024")
        if not 0 < self.default_planning_time_s <= self.max_planning_time_s:
            raise ConfigError(f"--default-planning-time must be in (0, {self.max_planning_time_s}] s")
        if self.api_token is not None and not self.api_token:
            raise ConfigError("the api token is empty")
        if self.curve_secret_key is not None:
            _check_curve_key(self.curve_secret_key)
        if not self.loopback and not self.api_token and not self.insecure:
            raise ConfigError(
                f"refusing to bind {self.host} (not loopback) without an api token; "
                "set PLANSIDECAR_API_TOKEN or --api-token, or pass --insecure")

    @property
    def curve_public_key(self) -> str | None:
        """The public key clients need (Z85), derived from the secret key; None without CURVE."""
        if self.curve_secret_key is None:
            return None
        import zmq

        return zmq.curve_public(self.curve_secret_key.encode("ascii")).decode("ascii")

    def budget_s(self, allowed_planning_time: float | None) -> float:
        """The planning budget of one request, in seconds."""
        wanted = allowed_planning_time if allowed_planning_time is not None else self.default_planning_time_s
        return min(wanted, self.max_planning_time_s)


def _check_curve_key(key: str) -> None:
    import zmq
    from zmq.utils import z85

    if not zmq.has("curve"):
        raise ConfigError("--curve-secret-key: this libzmq was built without CURVE")
    try:
        ok = len(key) == 40 and len(z85.decode(key)) == 32
    except (ValueError, KeyError, TypeError):
        ok = False
    if not ok:
        raise ConfigError("--curve-secret-key: expected a 40-character Z85 key (plansidecar keygen makes one)")
