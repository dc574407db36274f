"""Run a command in a process that may not use real-time scheduling (or only up to a limit)."""

from __future__ import annotations

import ctypes
import os
import resource
import subprocess
import sys
from typing import Any

import pytest

PR_CAPBSET_DROP, CAP_SYS_NICE = 24, 23


def _unprivileged(rtprio: int) -> None:
    """preexec_fn: a process without CAP_SYS_NICE (dropped from root's bounding set, so the
    exec'd program lacks it) and with RLIMIT_RTPRIO ``rtprio``."""
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_CAPBSET_DROP, CAP_SYS_NICE, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "PR_CAPBSET_DROP")
    resource.setrlimit(resource.RLIMIT_RTPRIO, (rtprio, rtprio))


def run_unprivileged(command: list[str], rtprio: int = 0, **kwargs: Any) -> subprocess.CompletedProcess[str]:
    """``subprocess.run`` (text, output captured) without CAP_SYS_NICE and with RLIMIT_RTPRIO
    ``rtprio``; skips the calling test where such a process cannot be made."""
    try:
        return subprocess.run(command, preexec_fn=lambda: _unprivileged(rtprio), capture_output=True, text=True,
                              **kwargs)
    except subprocess.TimeoutExpired:
        raise  # a hang is the test's failure, not a machine it cannot run on
    except subprocess.SubprocessError as exc:  # the preexec_fn failed: root without CAP_SETPCAP, say
        pytest.skip(f"cannot start a process without CAP_SYS_NICE here ({exc})")


def serve_unprivileged(*flags: str, port: int) -> subprocess.CompletedProcess[str]:
    """``plansidecar serve --robot panda`` with ``flags``, without the privilege and without any
    PLANSIDECAR_ setting from the environment: it is expected to refuse and exit."""
    command = [sys.executable, "-m", "plansidecar.service", "serve", "--robot", "panda", "--port", str(port),
               *flags]
    env = {k: v for k, v in os.environ.items() if not k.startswith("PLANSIDECAR_")}
    return run_unprivileged(command, 0, timeout=120, env=env)
