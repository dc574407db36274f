"""ZMQ endpoint strings: building them from host and port, and telling loopback from network."""

from __future__ import annotations

import ipaddress
import logging
from collections.abc import Sequence

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 5556
DEFAULT_ENDPOINT = f"tcp://{DEFAULT_HOST}:{DEFAULT_PORT}"
LOCAL_TRANSPORTS = ("ipc://", "inproc://")

_HOST_FORBIDDEN = frozenset("/?#@[]\\ \t\r\n")


def port_error(port: object) -> str | None:
    """Why ``port`` cannot address a TCP port, or None."""
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        return f"port must be an int in [1, 65535], got {port!r}"
    return None


def tcp_endpoint(host: str, port: int) -> str:
    """``tcp://host:port``, with an IPv6 literal bracketed; ValueError on a bad host or port."""
    if (problem := port_error(port)) is not None:
        raise ValueError(problem)
    if not isinstance(host, str) or not host:
        raise ValueError(f"host must be a non-empty hostname or IP address, got {host!r}")
    bare = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if ":" in bare:
        try:
            ipaddress.IPv6Address(bare)
        except ValueError:
            raise ValueError(f"host {host!r} is neither a hostname nor an IP address") from None
        return f"tcp://[{bare}]:{port}"
    if any(c in _HOST_FORBIDDEN for c in bare):
        raise ValueError(f"host {host!r} must be a bare hostname or IP address (no scheme, path or port)")
    return f"tcp://{bare}:{port}"


def check_endpoint(endpoint: object) -> str:
    """A ``tcp://host:port``, ``ipc://path`` or ``inproc://name`` string; ValueError otherwise."""
    if not isinstance(endpoint, str):
        raise ValueError(f"endpoint must be a string such as {DEFAULT_ENDPOINT!r}, got {type(endpoint).__name__}")
    if endpoint.startswith(LOCAL_TRANSPORTS) and len(endpoint.split("://", 1)[1]) > 0:
        return endpoint
    if not endpoint.startswith("tcp://"):
        raise ValueError(f"endpoint {endpoint!r} must start with tcp://, ipc:// or inproc://")
    host, sep, port = endpoint[len("tcp://"):].rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"endpoint {endpoint!r} must name a port: tcp://host:port")
    return tcp_endpoint(host, int(port))


def host_of(endpoint: str) -> str | None:
    """The host of a tcp endpoint (brackets stripped); None for ipc/inproc."""
    if not endpoint.startswith("tcp://"):
        return None
    host = endpoint[len("tcp://"):].rpartition(":")[0]
    return host[1:-1] if host.startswith("[") else host


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def warn_if_token_leaves_host(endpoints: Sequence[str], api_token: str | None, logger: logging.Logger) -> None:
    """ZMQ does not encrypt: say so when a token is about to cross a network (never the token)."""
    if not api_token:
        return
    remote = [e for e in endpoints if (h := host_of(e)) is not None and not is_loopback(h)]
    if remote:
        logger.warning(
            "the API token will be sent in plaintext over TCP to %s: ZMQ does not encrypt traffic; "
            "use an SSH tunnel, a VPN or TLS-terminating proxy for non-loopback servers",
            ", ".join(remote),
        )
