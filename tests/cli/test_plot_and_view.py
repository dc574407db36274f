"""`plansidecar plot` and `plansidecar view`: files in, a PNG or an offline HTML page out."""

from __future__ import annotations

import json
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from plansidecar.service.cli import main

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE, "not a PNG"
    assert head[12:16] == b"IHDR"
    width, height = struct.unpack(">II", head[16:24])
    return width, height


def test_plot_writes_a_png_with_a_panel_row_per_joint(traj_json: Path, tmp_path: Path) -> None:
    out = tmp_path / "plot.png"
    assert main(["plot", str(traj_json), "-o", str(out)]) == 0
    width, height = png_size(out)
    assert 800 <= width <= 2000
    assert 7 * 100 <= height <= 7 * 250  # seven joints, one row of panels each
    assert out.stat().st_size > 20_000  # lines were drawn, not an empty canvas


def test_plot_defaults_to_the_trajectory_name_with_png(traj_json: Path) -> None:
    assert main(["plot", str(traj_json)]) == 0
    png_size(traj_json.with_suffix(".png"))


def test_plot_reads_a_csv_trajectory(tmp_path: Path, traj_json: Path) -> None:
    csv = tmp_path / "traj.csv"
    assert main(["plot", str(traj_json), "-o", str(tmp_path / "a.png")]) == 0
    from plansidecar.service.tools.trajectory_file import load, save

    save(csv, load(traj_json))
    assert main(["plot", str(csv), "-o", str(tmp_path / "b.png")]) == 0
    png_size(tmp_path / "b.png")


def test_plot_of_a_file_that_is_not_json_is_one_clear_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{'trajectory': ")
    assert main(["plot", str(bad), "-o", str(tmp_path / "p.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("plansidecar plot: ") and "not JSON" in err and "\n" not in err
    assert not (tmp_path / "p.png").exists()


def test_plot_of_a_missing_file_names_it(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["plot", str(tmp_path / "nope.json")]) == 2
    assert "nope.json: cannot read" in capsys.readouterr().err


def test_plot_without_matplotlib_says_which_extra_to_install(traj_json: Path, tmp_path: Path) -> None:
    # A fresh interpreter in which importing matplotlib fails, as on an install without [viz].
    code = ("import sys; sys.modules['matplotlib'] = None\n"
            "from plansidecar.service.cli import main\n"
            f"sys.exit(main(['plot', {str(traj_json)!r}, '-o', {str(tmp_path / 'p.png')!r}]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("plansidecar plot: matplotlib is not installed; "
                                   "pip install 'plansidecar[viz]'")


def view_payload(page: str) -> dict:
    match = re.search(r'<script id="view-data" type="application/json">(.*?)</script>', page, re.S)
    assert match, "the page carries its data inline"
    return json.loads(match.group(1))


def test_view_writes_a_self_contained_page_that_plays_every_row(traj_json: Path, tmp_path: Path) -> None:
    out = tmp_path / "view.html"
    assert main(["view", str(traj_json), "-o", str(out)]) == 0
    page = out.read_text()
    assert page.startswith("<!DOCTYPE html>")
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", page), "nothing may load from the network"
    data = view_payload(page)
    assert len(data["t"]) == 121 and data["t"][0] == 0.0 and data["t"][-1] == 2.0
    assert len(data["points"]) == 121 and data["edges"]
    assert len(data["scene"]) == 12 + 2 * 20 + 4  # the table box's 12 edges, the can's two rims and 4 sides
    assert len(data["attached"]) == 1 and len(data["attachedPoses"][0]) == 1


def test_view_stick_figure_follows_forward_kinematics(traj_json: Path, tmp_path: Path) -> None:
    out = tmp_path / "view.html"
    assert main(["view", str(traj_json), "-o", str(out)]) == 0
    data = view_payload(out.read_text())
    base = data["points"][0][0]
    assert base == [0.0, 0.0, 0.0]  # panda_link0 is the base frame
    # The panda's shoulder (link1) sits 0.333 m above the base whatever the joints do.
    assert data["points"][0][1] == [0.0, 0.0, 0.333] and data["points"][-1][1] == [0.0, 0.0, 0.333]
    assert data["tip"][0] != data["tip"][-1]  # the hand moved


def test_view_of_a_trajectory_for_another_robot_names_the_joints(traj_json: Path, tmp_path: Path,
                                                                capsys: pytest.CaptureFixture) -> None:
    assert main(["view", str(traj_json), "--robot", "ur5", "-o", str(tmp_path / "v.html")]) == 2
    err = capsys.readouterr().err
    assert "panda_joint1" in err and "'ur5'" in err
    assert not (tmp_path / "v.html").exists()


def test_view_of_an_unknown_robot_lists_the_built_ins(traj_json: Path, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture) -> None:
    assert main(["view", str(traj_json), "--robot", "pandaa", "-o", str(tmp_path / "v.html")]) == 2
    err = capsys.readouterr().err
    assert "unknown robot 'pandaa'" in err and "panda" in err


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


@pytest.mark.skipif(CHROMIUM is None, reason="needs a headless chromium (apt install chromium)")
def test_view_page_plays_in_a_headless_browser(traj_json: Path, tmp_path: Path) -> None:
    out = tmp_path / "view.html"
    assert main(["view", str(traj_json), "-o", str(out)]) == 0
    # --dump-dom prints the page after its script ran for 1.5 s of virtual time. Headless
    # chromium now and then dumps before the script ran (1 run in ~6 here): up to 3 tries.
    pattern = re.compile(r'<span id="clock">t = ([0-9.]+) / 2\.00 s +\(frame (\d+)/121\)</span>')
    for attempt in range(3):
        proc = subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu",
                               f"--user-data-dir={tmp_path / f'chrome{attempt}'}", "--virtual-time-budget=1500",
                               "--dump-dom", out.as_uri()], capture_output=True, text=True, timeout=90)
        clock = pattern.search(proc.stdout)
        if clock:
            break
    span = re.search(r'<span id="clock">[^<]*</span>', proc.stdout)
    assert clock, f"the script did not run in 3 tries: {span.group(0) if span else 'no clock span'}; " + \
        proc.stderr[-300:]
