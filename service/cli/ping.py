"""``plansidecar ping``: one health probe; exit 0 when the server answers healthy, 1 otherwise.

Healthy means: it answered within the timeout, with ``status: ok`` and at least one worker
alive. Uses pyzmq and msgpack directly, so it works where only the client extra is installed.

It reads the token and the CURVE key the way ``serve`` does (option, file, environment), so a
container or pod healthcheck running beside the server needs no arguments: with the server's
own ``PLANSIDECAR_CURVE_SECRET_KEY(_FILE)`` in the environment, the public key is derived from it.
A wrong or missing CURVE key shows as "no reply" (libzmq drops the failed handshake silently).
"""

from __future__ import annotations

import argparse
import json
import os
import uuid
from typing import Any

from . import CliError
from .serve import CURVE_SECRET_ENV, token_from

CURVE_SERVER_ENV = "PLANSIDECAR_CURVE_SERVER_KEY"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("ping", help="check that a server answers (exit 0 healthy, 1 not)",
                              description="Send one ping; print a one-line summary; exit 0 when healthy.")
    p.add_argument("--host", help="server host [PLANSIDECAR_HOST, default 127.0.0.1]")
    p.add_argument("--port", type=int, help="server port [PLANSIDECAR_PORT, default 5556]")
    p.add_argument("--token", help="api token [PLANSIDECAR_API_TOKEN or MOVEIT2_API_TOKEN]")
    p.add_argument("--token-file", help="read the api token from this file [PLANSIDECAR_API_TOKEN_FILE]")
    p.add_argument("--curve-server-key", metavar="KEY_OR_FILE",
                   help="the server's CURVE public key (Z85) or key file, for a server run with "
                        "--curve-secret-key [PLANSIDECAR_CURVE_SERVER_KEY; inside the server's own "
                        "environment it is derived from PLANSIDECAR_CURVE_SECRET_KEY(_FILE)]")
    p.add_argument("--timeout-ms", type=int, default=2000, help="give up after this long (default 2000)")
    p.add_argument("--json", action="store_true", help="print the whole reply as JSON")
    p.set_defaults(run=run)


def ping(host: str, port: int, token: str | None, timeout_ms: int,
         curve_server_key: str | None = None) -> dict[str, Any] | None:
    """The server's reply, or None when nothing came back in time (also: a failed CURVE handshake)."""
    import msgpack
    import zmq

    if host in ("0.0.0.0", "*", ""):
        host = "127.0.0.1"  # the bind-everything address of the server's env, reached locally
    address = f"tcp://[{host}]:{port}" if ":" in host else f"tcp://{host}:{port}"
    request_id = uuid.uuid4().hex
    request: dict[str, Any] = {"endpoint": "ping", "data": {}, "request_id": request_id}
    if token:
        request["api_token"] = token
    context = zmq.Context()
    sock = context.socket(zmq.DEALER)
    sock.setsockopt(zmq.LINGER, 0)
    if ":" in host:
        sock.setsockopt(zmq.IPV6, 1)
    if curve_server_key is not None:
        public, secret = zmq.curve_keypair()  # a throwaway client keypair: the server trusts the token
        sock.curve_serverkey = curve_server_key.encode("ascii")
        sock.curve_publickey = public
        sock.curve_secretkey = secret
    try:
        sock.connect(address)
        sock.send_multipart([b"", msgpack.packb(request, use_bin_type=True)])
        deadline_ms = timeout_ms
        while sock.poll(deadline_ms, zmq.POLLIN):
            frames = sock.recv_multipart()
            reply = msgpack.unpackb(frames[-1], raw=False)
            if isinstance(reply, dict) and reply.get("request_id") == request_id:
                return reply
        return None
    finally:
        sock.close(0)
        context.term()


def summary(reply: dict[str, Any]) -> str:
    if "error" in reply:
        return f"error: {reply['error']}"
    workers = reply.get("workers") or {}
    return (f"{reply.get('status')}: {reply.get('robot')} (plansidecar {reply.get('version')}), "
            f"workers {workers.get('alive')}/{workers.get('total')}, in_flight {reply.get('in_flight')}, "
            f"queued {reply.get('queued')}, uptime {reply.get('uptime_s')} s")


def healthy(reply: dict[str, Any]) -> bool:
    workers = reply.get("workers") or {}
    return reply.get("status") == "ok" and isinstance(workers.get("alive"), int) and workers["alive"] >= 1


def run(args: argparse.Namespace) -> int:
    host = args.host or os.environ.get("PLANSIDECAR_HOST") or "127.0.0.1"
    try:
        port = args.port or int(os.environ.get("PLANSIDECAR_PORT") or 5556)
    except ValueError as exc:
        raise CliError(f"PLANSIDECAR_PORT: {exc}") from exc
    token = token_from(args.token, args.token_file)
    reply = ping(host, port, token, args.timeout_ms, curve_server_key(args))
    if reply is None:
        print(f"no reply from {host}:{port} within {args.timeout_ms} ms")
        return 1
    print(json.dumps(reply, sort_keys=True) if args.json else summary(reply))
    return 0 if healthy(reply) else 1


def curve_server_key(args: argparse.Namespace) -> str | None:
    """The server's public key: given, or derived where the server's own secret is configured."""
    from .keygen import public_of, read_key
    from .serve import curve_secret_key

    value = args.curve_server_key or os.environ.get(CURVE_SERVER_ENV)
    if value:
        return read_key(value, "--curve-server-key", secret=False)
    if any(os.environ.get(name) for name in CURVE_SECRET_ENV):  # a healthcheck beside the server
        secret = curve_secret_key(argparse.Namespace(curve_secret_key=None))
        return public_of(secret) if secret else None
    return None
