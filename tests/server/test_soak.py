"""A bounded soak: 16 concurrent clients, a seeded mix of ping, plan (random worlds) and reset.
Every request gets exactly one reply, at the client that sent it, carrying its own request_id;
the server's memory and open fds do not grow between warm-up and the end.

The full-size run (16 x 200, with figures) is ``python -m bench.soak``; this is the same code
on a smaller round, so ``make test`` stays fast.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # bench/ is not an installed package

from bench.soak import SoakOptions, run_soak  # noqa: E402

SERVER_RSS_TOLERANCE_KIB = 8 * 1024
"""Allocator noise of the server process over one small round (measured: +0.4 to +1.9 MiB)."""
WORKERS_RSS_TOLERANCE_KIB = 48 * 1024
"""Both workers together; their geometry caches are bounded LRUs (measured: +10.6 MiB)."""


def test_soak_every_request_answered_once_to_its_sender_and_the_server_stays_flat(plansidecar_server) -> None:
    report = run_soak(plansidecar_server.endpoint, plansidecar_server.pid,
                      SoakOptions(clients=16, requests_per_client=40, warmup_per_client=15, seed=11))
    assert report.sent == 16 * 40 and report.replied == report.sent
    assert (report.missing, report.duplicated, report.misrouted) == (0, 0, 0)
    assert not report.unexpected, report.unexpected
    assert set(report.by_kind) == {"ping", "plan", "reset"}
    assert report.by_code["success"] > 0
    warm, end = report.warm, report.end
    assert warm is not None and end is not None and end.workers == warm.workers == 2
    assert end.server_fds <= warm.server_fds and end.workers_fds <= warm.workers_fds
    assert end.server_rss_kib - warm.server_rss_kib <= SERVER_RSS_TOLERANCE_KIB
    assert end.workers_rss_kib - warm.workers_rss_kib <= WORKERS_RSS_TOLERANCE_KIB
