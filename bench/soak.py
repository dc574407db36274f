"""``python -m bench.soak``: many concurrent clients, mixed requests, and a server that must not drift.

Each client is a thread with its own DEALER socket that keeps ``window`` requests in flight: a
seeded mix of ping, plan (random box worlds in the client's own scene) and reset. Every reply
is matched to the request_id its client sent; the run counts missing, duplicated and misrouted
replies (all must be 0) and any error code that should not occur (overloaded, internal_error).

The server's footprint -- VmRSS and open fds of the server process and of its workers -- is
measured twice with every client connected and idle: after a warm-up round, and at the end.
A server that leaks per request shows it as growth between the two.

Default: 16 clients x 200 requests (+ 20 warm-up each) against ``serve --workers 2``; about two
minutes on 2 cores. tests/server/test_soak.py runs a smaller round on every ``make test``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import msgpack
import zmq

HOME = [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
PANDA_LIMITS = [(-2.8973, 2.8973), (-1.7628, 1.7628), (-2.8973, 2.8973), (-3.0718, -0.0698),
                (-2.8973, 2.8973), (-0.0175, 3.7525), (-2.8973, 2.8973)]
"""Panda joint position limits, radians (targets are drawn inside them)."""
KIND_WEIGHTS = {"ping": 35, "plan": 55, "reset": 10}
PLAN_CODES = {"success", "invalid_request", "unknown_planning_group", "invalid_goal", "start_state_in_collision",
              "start_state_out_of_bounds", "goal_in_collision", "goal_out_of_bounds", "no_ik_solution",
              "planning_failed", "timed_out", "time_parameterization_failed"}


@dataclass
class SoakOptions:
    clients: int = 16
    requests_per_client: int = 200
    warmup_per_client: int = 20
    window: int = 2
    """Requests each client keeps in flight on its one socket."""
    seed: int = 7
    planning_time_s: float = 0.3
    """allowed_planning_time of every plan (s)."""
    reply_timeout_s: float = 60.0
    """A request without a reply after this long counts as missing."""


@dataclass
class Footprint:
    server_rss_kib: int
    workers_rss_kib: int
    server_fds: int
    workers_fds: int
    workers: int


@dataclass
class SoakReport:
    options: SoakOptions
    sent: int = 0
    replied: int = 0
    missing: int = 0
    duplicated: int = 0
    misrouted: int = 0
    """Replies whose request_id is not one this client has in flight."""
    unexpected: Counter[str] = field(default_factory=Counter)
    """Codes no request of this soak should get (overloaded, internal_error ...)."""
    by_kind: Counter[str] = field(default_factory=Counter)
    by_code: Counter[str] = field(default_factory=Counter)
    latency_ms: dict[str, list[float]] = field(default_factory=dict)
    warm: Footprint | None = None
    end: Footprint | None = None
    duration_s: float = 0.0
    """Main phase only (after warm-up)."""

    @property
    def clean(self) -> bool:
        return not (self.missing or self.duplicated or self.misrouted or self.unexpected)


# -- the server's footprint -------------------------------------------------------------------------

def _status_kib(pid: int, key: str = "VmRSS") -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    return 0


def _children(pid: int) -> list[int]:
    kids: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids += [int(c) for c in (task / "children").read_text().split()]
    return kids


def footprint(server_pid: int) -> Footprint:
    """RSS and fds of the server and of its worker processes (multiprocessing's tracker excluded)."""
    workers = []
    for child in _children(server_pid):
        try:
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
        except OSError:
            continue
        if b"multiprocessing.spawn" in cmdline and b"resource_tracker" not in cmdline:
            workers.append(child)
    return Footprint(
        server_rss_kib=_status_kib(server_pid),
        workers_rss_kib=sum(_status_kib(w) for w in workers),
        server_fds=len(os.listdir(f"/proc/{server_pid}/fd")),
        workers_fds=sum(len(os.listdir(f"/proc/{w}/fd")) for w in workers),
        workers=len(workers),
    )


# -- requests ---------------------------------------------------------------------------------------

def random_world(rng: random.Random) -> list[dict[str, Any]]:
    boxes = []
    for j in range(rng.randint(0, 4)):
        radius, angle = rng.uniform(0.35, 0.9), rng.uniform(-math.pi, math.pi)
        boxes.append({"id": f"box{j}", "pose": {"position": [radius * math.cos(angle), radius * math.sin(angle),
                                                            rng.uniform(0.0, 1.0)]},
                      "primitives": [{"type": "box", "dimensions": [rng.uniform(0.04, 0.2) for _ in range(3)]}]})
    return boxes


def random_request(rng: random.Random, client: int, options: SoakOptions) -> dict[str, Any]:
    kind = rng.choices(list(KIND_WEIGHTS), weights=list(KIND_WEIGHTS.values()))[0]
    if kind == "ping":
        return {"endpoint": "ping"}
    if kind == "reset":
        return {"endpoint": "reset", "data": {"options": {"seed": rng.randrange(2**31)}}}
    target = {f"panda_joint{j + 1}": min(hi - 0.05, max(lo + 0.05, HOME[j] + rng.uniform(-0.8, 0.8)))
              for j, (lo, hi) in enumerate(PANDA_LIMITS)}
    data: dict[str, Any] = {"joint_state": HOME, "target_joints": target, "scene": f"soak{client}",
                            "allowed_planning_time": options.planning_time_s}
    if rng.random() < 0.7:
        data["world_update"] = {"is_diff": False, "collision_objects": random_world(rng)}
    return {"endpoint": "plan", "data": data}


def reply_code(kind: str, reply: dict[str, Any]) -> tuple[str, bool]:
    """(code, expected) of one reply."""
    if "error" in reply:
        return str(reply["error"]).split(":", 1)[0], False
    code = str(reply.get("status", "")).split(":", 1)[0]
    return code, (code in PLAN_CODES) if kind == "plan" else code == "ok"


# -- clients ----------------------------------------------------------------------------------------

class _Client(threading.Thread):
    def __init__(self, index: int, endpoint: str, options: SoakOptions, report: SoakReport, lock: threading.Lock,
                 warm: threading.Barrier, done: threading.Barrier, context: zmq.Context) -> None:
        super().__init__(name=f"soak-client-{index}", daemon=True)
        self.index, self.endpoint, self.options, self.report, self.lock = index, endpoint, options, report, lock
        self.warm, self.done, self.context = warm, done, context
        self.rng = random.Random(options.seed * 1_000_003 + index)
        self.error: BaseException | None = None

    def run(self) -> None:
        sock = self.context.socket(zmq.DEALER)
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(self.endpoint)
        try:
            self._round(sock, "warm", self.options.warmup_per_client)
            self.warm.wait()
            self.warm.wait()  # the footprint is measured between the two waits
            self._round(sock, "main", self.options.requests_per_client)
            self.done.wait()
            self.done.wait()
        except threading.BrokenBarrierError:
            pass
        except BaseException as exc:  # noqa: BLE001 - reported by the runner
            self.error = exc
            self.warm.abort()
            self.done.abort()
        finally:
            sock.close(0)

    def _round(self, sock: zmq.Socket, phase: str, count: int) -> None:
        in_flight: dict[str, tuple[str, float]] = {}
        answered: set[str] = set()
        sent = 0
        stats: list[tuple[str, str, bool, float]] = []
        misrouted = duplicated = 0
        while sent < count or in_flight:
            while sent < count and len(in_flight) < self.options.window:
                message = random_request(self.rng, self.index, self.options)
                rid = f"c{self.index}:{phase}:{sent}"
                message["request_id"] = rid
                in_flight[rid] = (message["endpoint"], time.monotonic())
                sock.send_multipart([b"", msgpack.packb(message, use_bin_type=True)])
                sent += 1
            if not sock.poll(int(self.options.reply_timeout_s * 1000), zmq.POLLIN):
                break  # what is still in flight is missing
            reply = msgpack.unpackb(sock.recv_multipart()[-1], raw=False)
            rid = reply.get("request_id") if isinstance(reply, dict) else None
            if rid in in_flight:
                kind, t0 = in_flight.pop(rid)
                answered.add(rid)
                code, expected = reply_code(kind, reply)
                stats.append((kind, code, expected, 1000 * (time.monotonic() - t0)))
            elif rid in answered:
                duplicated += 1
            else:
                misrouted += 1
        while sock.poll(200, zmq.POLLIN):  # a second reply to anything would show up here
            reply = msgpack.unpackb(sock.recv_multipart()[-1], raw=False)
            rid = reply.get("request_id") if isinstance(reply, dict) else None
            duplicated += rid in answered
            misrouted += rid not in answered
        if phase == "warm":
            return
        with self.lock:
            r = self.report
            r.sent += sent
            r.replied += len(stats)
            r.missing += len(in_flight)
            r.duplicated += duplicated
            r.misrouted += misrouted
            for kind, code, expected, ms in stats:
                r.by_kind[kind] += 1
                r.by_code[code] += 1
                r.latency_ms.setdefault(kind, []).append(ms)
                if not expected:
                    r.unexpected[code] += 1


def run_soak(endpoint: str, server_pid: int, options: SoakOptions) -> SoakReport:
    """Run the clients against a server already listening at ``endpoint``."""
    report = SoakReport(options)
    lock = threading.Lock()
    warm = threading.Barrier(options.clients + 1)
    done = threading.Barrier(options.clients + 1)
    context = zmq.Context()
    clients = [_Client(i, endpoint, options, report, lock, warm, done, context) for i in range(options.clients)]
    try:
        for c in clients:
            c.start()
        wait_s = options.reply_timeout_s * (options.warmup_per_client + options.requests_per_client + 2)
        warm.wait(wait_s)
        time.sleep(0.5)  # replies flushed, workers idle
        report.warm = footprint(server_pid)
        warm.wait(wait_s)
        started = time.monotonic()
        done.wait(wait_s)
        report.duration_s = time.monotonic() - started
        time.sleep(0.5)
        report.end = footprint(server_pid)
        done.wait(wait_s)
        for c in clients:
            c.join(10)
    finally:
        warm.abort()
        done.abort()
        context.term()
    failed = [c.error for c in clients if c.error is not None]
    if failed:
        raise RuntimeError(f"{len(failed)} soak clients failed; first: {failed[0]!r}") from failed[0]
    return report


# -- reporting --------------------------------------------------------------------------------------

def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")


def markdown(report: SoakReport, command: str) -> str:
    o, w, e = report.options, report.warm, report.end
    assert w is not None and e is not None
    lines = [
        f"### Soak: {o.clients} clients x {o.requests_per_client} requests (+{o.warmup_per_client} warm-up), "
        f"window {o.window}, seed {o.seed}",
        "",
        f"`{command}`",
        "",
        f"- {report.sent} requests in {report.duration_s:.1f} s ({report.sent / max(report.duration_s, 1e-9):.0f}/s): "
        + ", ".join(f"{k} {n}" for k, n in sorted(report.by_kind.items())),
        f"- replies {report.replied}; missing {report.missing}, duplicated {report.duplicated}, "
        f"misrouted {report.misrouted}, unexpected codes {dict(report.unexpected) or 0}",
        "- codes: " + ", ".join(f"{k} {n}" for k, n in report.by_code.most_common()),
        "- latency p50 / p99 (ms): " + "; ".join(
            f"{k} {percentile(v, 0.5):.1f} / {percentile(v, 0.99):.1f}" for k, v in sorted(report.latency_ms.items())),
        "",
        "| footprint | after warm-up | end | change |",
        "|---|---|---|---|",
        f"| server RSS (MiB) | {w.server_rss_kib / 1024:.1f} | {e.server_rss_kib / 1024:.1f} | "
        f"{(e.server_rss_kib - w.server_rss_kib) / 1024:+.1f} |",
        f"| workers RSS (MiB, {e.workers} processes) | {w.workers_rss_kib / 1024:.1f} | {e.workers_rss_kib / 1024:.1f} | "
        f"{(e.workers_rss_kib - w.workers_rss_kib) / 1024:+.1f} |",
        f"| server open fds | {w.server_fds} | {e.server_fds} | {e.server_fds - w.server_fds:+d} |",
        f"| workers open fds | {w.workers_fds} | {e.workers_fds} | {e.workers_fds - w.workers_fds:+d} |",
    ]
    return "\n".join(lines)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_ready(endpoint: str, process: subprocess.Popen, timeout_s: float = 180.0) -> None:
    context = zmq.Context.instance()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"server exited with {process.returncode}")
        sock = context.socket(zmq.DEALER)
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(endpoint)
        sock.send_multipart([b"", msgpack.packb({"endpoint": "ping"})])
        ready = sock.poll(500, zmq.POLLIN)
        sock.close(0)
        if ready:
            return
    raise RuntimeError(f"server not ready within {timeout_s} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.soak", description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=16)
    parser.add_argument("--requests", type=int, default=200, help="per client, after warm-up")
    parser.add_argument("--warmup", type=int, default=20, help="per client")
    parser.add_argument("--window", type=int, default=2, help="requests in flight per client")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--json", type=Path, help="also write the report here")
    args = parser.parse_args(argv)
    options = SoakOptions(args.clients, args.requests, args.warmup, args.window, args.seed)
    port = _free_port()
    endpoint = f"tcp://127.0.0.1:{port}"
    log = tempfile.NamedTemporaryFile(prefix="plansidecar-soak-", suffix=".log", delete=False)  # noqa: SIM115
    env = {k: v for k, v in os.environ.items() if not k.startswith("PLANSIDECAR_") and k != "MOVEIT2_API_TOKEN"}
    process = subprocess.Popen([sys.executable, "-m", "plansidecar.service", "serve", "--robot", "panda", "--host",
                                "127.0.0.1", "--port", str(port), "--workers", str(args.workers)],
                               stdout=log, stderr=log, env=env)
    try:
        _wait_ready(endpoint, process)
        report = run_soak(endpoint, process.pid, options)
    finally:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(60)
        except subprocess.TimeoutExpired:
            process.kill()
        log.close()
    command = "python -m bench.soak" + ("" if argv is None and len(sys.argv) == 1 else " " + " ".join(
        argv if argv is not None else sys.argv[1:]))
    print(markdown(report, command))
    print(f"\nserver log: {log.name}")
    if args.json is not None:
        args.json.write_text(json.dumps(_str_keys({**asdict(report), "clean": report.clean}), indent=2, default=str))
    return 0 if report.clean else 1


if __name__ == "__main__":
    sys.exit(main())


def _str_keys(value: Any) -> Any:
    """JSON maps need string keys; some counters here are keyed by (kind, code) tuples."""
    if isinstance(value, dict):
        return {(k if isinstance(k, str) else "/".join(map(str, k)) if isinstance(k, tuple) else str(k)):
                _str_keys(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_str_keys(v) for v in value]
    return value
