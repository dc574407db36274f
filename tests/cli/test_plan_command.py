"""`plansidecar plan`: in process and against a running server, with the files it writes."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from cli_samples import PANDA_ARM, PANDA_READY

from plansidecar.service.cli import main
from plansidecar.service.tools.trajectory_file import FORMAT, load

GOAL = '{"panda_joint1": 0.5, "panda_joint4": -1.8}'
BIN = Path(sys.executable).parent
TOKEN = "plan-test-token"


def run_cli(*args: str, timeout_s: float = 60) -> subprocess.CompletedProcess:
    """The installed command, as a user runs it (a fresh process: no state shared with the tests)."""
    return subprocess.run([str(BIN / "plansidecar"), *args], capture_output=True, text=True, timeout=timeout_s)


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory) -> tuple[subprocess.CompletedProcess, Path]:
    """One in-process plan of GOAL, written as JSON (shared: planning once is enough for the file tests)."""
    out = tmp_path_factory.mktemp("plan") / "traj.json"
    return run_cli("plan", "--robot", "panda", "--target-joints", GOAL, "-o", str(out)), out


def test_in_process_plan_prints_a_summary_and_exits_0(planned: tuple[subprocess.CompletedProcess, Path]) -> None:
    proc, _ = planned
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("status     success")
    assert any(line.startswith("duration   ") and " rows, every " in line for line in lines)
    assert any(line.startswith("timings    ") for line in lines)
    assert "planning" in proc.stderr  # progress goes to stderr, the summary to stdout


def test_the_json_file_is_the_reply_with_robot_group_limits_and_start(
        planned: tuple[subprocess.CompletedProcess, Path]) -> None:
    _, out = planned
    body = json.loads(out.read_text())
    assert body["format"] == FORMAT and body["success"] is True and body["joint_names"] == PANDA_ARM
    assert body["robot"]["name"] == "panda" and body["group"] == "arm"
    assert body["limits"]["position"][3] == [-3.0718, -0.0698] and body["limits"]["acceleration"][0] == 7.5
    rows = body["trajectory"]
    assert rows[0][0] == 0.0 and rows[0][1:] == pytest.approx(PANDA_READY)
    assert rows[-1][1] == pytest.approx(0.5, abs=1e-3) and rows[-1][4] == pytest.approx(-1.8, abs=1e-3)
    assert len(body["start_state"]["positions"]) == 9  # every actuated joint, fingers too


def test_a_planned_trajectory_plots_within_its_limits(planned: tuple[subprocess.CompletedProcess, Path],
                                                      tmp_path: Path) -> None:
    _, out = planned
    from plansidecar.service.tools.plot import derivatives

    traj = load(out)
    _, q, qd, _ = derivatives(traj)
    assert (abs(qd).max(axis=0) <= [v * 1.05 for v in traj.limits.velocity]).all()
    assert main(["plot", str(out), "-o", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_planned_trajectory_views(planned: tuple[subprocess.CompletedProcess, Path], tmp_path: Path) -> None:
    _, out = planned
    assert main(["view", str(out), "-o", str(tmp_path / "v.html")]) == 0
    assert "view-data" in (tmp_path / "v.html").read_text()


def test_pose_goal_with_a_world_file_writes_csv(tmp_path: Path) -> None:
    world = tmp_path / "scene.yaml"
    world.write_text("collision_objects:\n"
                     "  - id: post\n"
                     "    primitives: [{type: box, dimensions: [0.05, 0.05, 0.3]}]\n"
                     "    primitive_poses: [{position: [-0.4, -0.4, 0.15]}]\n")
    out = tmp_path / "traj.csv"
    proc = run_cli("plan", "--target-pose", "0.4,0.2,0.5,0,1,0,0", "--world", str(world), "-o", str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    header, *rows = out.read_text().splitlines()
    assert header == "t," + ",".join(PANDA_ARM) and len(rows) >= 2


def test_a_failed_plan_prints_its_status_exits_1_and_writes_nothing(tmp_path: Path) -> None:
    world = tmp_path / "cage.json"
    world.write_text(json.dumps({"collision_objects": [
        {"id": "cage", "primitives": [{"type": "box", "dimensions": [0.6, 0.6, 0.6]}],
         "primitive_poses": [{"position": [0.0, 0.0, 0.5]}]}]}))
    out = tmp_path / "traj.json"
    proc = run_cli("plan", "--target-joints", GOAL, "--world", str(world), "-o", str(out))
    assert proc.returncode == 1
    assert proc.stdout.startswith("status     start_state_in_collision")
    assert not out.exists() and "Traceback" not in proc.stderr


def test_bad_json_is_one_line_naming_the_flag(capsys: pytest.CaptureFixture) -> None:
    assert main(["plan", "--target-joints", '{"panda_joint1": 0.5']) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("plansidecar plan: --target-joints: not JSON") and "\n" not in err


def test_a_pose_of_six_numbers_is_refused_before_planning(capsys: pytest.CaptureFixture) -> None:
    assert main(["plan", "--target-pose", "0.4,0.2,0.5,1,0,0"]) == 2
    assert "expected 7 numbers, got 6" in capsys.readouterr().err


def test_a_non_finite_joint_value_is_refused_as_the_server_would(capsys: pytest.CaptureFixture) -> None:
    assert main(["plan", "--target-joints", '{"panda_joint1": NaN}']) == 2
    assert "invalid_request:target_joints[panda_joint1]: must be finite" in capsys.readouterr().err


def test_an_unknown_robot_lists_the_built_ins() -> None:
    proc = run_cli("plan", "--robot", "pnada", "--target-joints", GOAL)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()[-1]
    assert err.startswith("plansidecar plan: unknown robot 'pnada'; built-ins: panda")
    assert "Traceback" not in proc.stderr


def test_no_server_running_is_a_clear_error_within_the_timeout() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free, and nothing listens on it
    proc = run_cli("plan", "--port", str(port), "--target-joints", GOAL, "--timeout-ms", "1000", timeout_s=30)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1] == (
        f"plansidecar plan: no reply from tcp://127.0.0.1:{port} within 1000 ms; "
        "is `plansidecar serve` running there?")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[int]:
    """A real `plansidecar serve` on a free loopback port, with a token and one worker."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    log = tmp_path_factory.mktemp("server") / "serve.log"
    env = {**os.environ, "PLANSIDECAR_API_TOKEN": TOKEN, "XDG_CACHE_HOME": str(log.parent / "cache")}
    proc = subprocess.Popen([str(BIN / "plansidecar"), "serve", "--port", str(port), "--workers", "1"],
                            env=env, stdout=log.open("w"), stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 90
        while run_cli("ping", "--port", str(port), "--token", TOKEN, "--timeout-ms", "500").returncode != 0:
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.2)
        yield port
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(40)


def test_plan_on_a_running_server_writes_the_same_file_format(server: int, tmp_path: Path) -> None:
    out = tmp_path / "traj.json"
    proc = run_cli("plan", "--port", str(server), "--token", TOKEN, "--target-joints", GOAL, "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert f"tcp://127.0.0.1:{server}" in proc.stdout.splitlines()[0]
    traj = load(out)
    assert traj.joint_names == PANDA_ARM and traj.rows[-1][1] == pytest.approx(0.5, abs=1e-3)
    assert traj.robot["name"] == "panda" and traj.limits.velocity == [2.175] * 4 + [2.61] * 3
    assert traj.group == "arm"


def test_plan_on_a_server_with_the_wrong_token_says_unauthorized(server: int) -> None:
    proc = run_cli("plan", "--port", str(server), "--token", "wrong", "--target-joints", GOAL)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()[-1]
    assert "unauthorized" in err and "wrong" not in err  # the token itself is never echoed


def test_plan_for_another_robot_than_the_server_runs_is_refused(server: int) -> None:
    proc = run_cli("plan", "--port", str(server), "--token", TOKEN, "--robot", "ur5", "--target-joints", GOAL)
    assert proc.returncode == 2
    assert "plans for 'panda', not 'ur5'" in proc.stderr


def test_a_world_file_that_holds_no_world_is_refused_by_name(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    problems = tmp_path / "problems.json"
    problems.write_text(json.dumps({"scenario": "table", "problems": [{"world": {}}]}))
    assert main(["plan", "--target-joints", GOAL, "--world", str(problems)]) == 2
    err = capsys.readouterr().err
    assert f"--world: {problems} holds no world_update" in err


def test_a_world_with_a_bad_object_names_the_object(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    world = tmp_path / "scene.yaml"
    world.write_text("collision_objects:\n  - id: table\n    primitives: [{type: box, dimensions: [1, 1]}]\n")
    assert main(["plan", "--target-joints", GOAL, "--world", str(world)]) == 2
    assert "collision object 'table'.primitives[0].dimensions: expected 3 numbers, got 2" in capsys.readouterr().err


def test_an_unknown_group_fails_with_the_groups_the_robot_has() -> None:
    proc = run_cli("plan", "--group", "left_arm", "--target-joints", GOAL)
    assert proc.returncode == 1
    assert proc.stdout.startswith("status     unknown_planning_group:'left_arm'; this robot has arm, hand")
