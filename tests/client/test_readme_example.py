"""The README's Python example runs as written against a served panda (only the port differs)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

README_EXAMPLE = '''\
from plansidecar.client import PlannerClient, create_policy

ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]  # panda "ready" pose, radians
with PlannerClient("tcp://127.0.0.1:5556") as client:  # typed results
    plan = client.plan(ready, "arm", target_joints={"panda_joint1": 0.8})
    print(plan.status, f"{plan.duration_s:.2f} s,", len(plan.trajectory), "rows of [t, q1..q7]")

policy = create_policy("moveit2", port=5556)  # drop-in for strands-robots' MoveIt2Policy
actions = policy.get_actions_sync({"observation.state": ready}, "reach", target_pose=[0.4, 0.2, 0.5, 0, 1, 0, 0])
print(len(actions), "actions, last:", actions[-1])
'''


def test_readme_shows_exactly_this_example() -> None:
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert f"```python\n{README_EXAMPLE}```" in readme


def test_readme_example_is_at_most_ten_lines() -> None:
    assert len(README_EXAMPLE.splitlines()) <= 10


def test_readme_example_runs_against_a_served_panda(plansidecar_server) -> None:  # noqa: ANN001
    code = README_EXAMPLE.replace("5556", str(plansidecar_server.port))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    first, second = run.stdout.splitlines()
    assert first.startswith("success ") and "rows of [t, q1..q7]" in first
    assert "actions, last: {'panda_joint1':" in second
    assert run.stderr == ""
