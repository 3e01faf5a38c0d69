"""Rerun's web viewer shows a RerunRecorder recording in headless Chromium (Debian's chromium and
chromium-driver, driven by selenium): scripts/rerun_web_screenshot.py, which drew
docs/rerun-web-viewer.png. And the recorder's live mode on a machine with no display serves the
web viewer on localhost, its URL printed."""

import os
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _chromium_or_skip():
    if shutil.which("chromium") and shutil.which("chromedriver"):
        return
    if os.environ.get("LINEFOLLOW_REQUIRE_CHROMIUM"):
        pytest.fail("scripts/test.sh installed chromium, but chromium or chromedriver is missing")
    pytest.skip("needs Debian's chromium and chromium-driver (scripts/test.sh installs them)")


def _processes_naming(text: str) -> list[int]:
    """The live processes whose command line contains ``text``."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and text.encode() in (proc / "cmdline").read_bytes():
                pids.append(int(proc.name))
        except OSError:
            continue
    return pids


def test_the_served_web_viewer_draws_the_recording_in_headless_chromium(tmp_path):
    _chromium_or_skip()
    from PIL import Image

    shot = tmp_path / "viewer.png"
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "rerun_web_screenshot.py"), str(shot)]
        + ["--seconds", "4", "--wait", "60"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    assert "title='Rerun Viewer' size=1280x800 steps=100" in out.stdout, out.stdout + out.stderr
    # the viewer it served is gone with it (its recording's name sits in its command line)
    deadline = time.monotonic() + 15
    while _processes_naming(str(shot.with_suffix(".rrd"))) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert _processes_naming(str(shot.with_suffix(".rrd"))) == []
    img = np.asarray(Image.open(shot).convert("L"))
    # the camera view (the layout's top-left panel) shows the frame: the dark ground and the
    # white line; before the data is drawn the panel is blank (white)
    panel = img[150:500, 5:475]
    assert (panel < 80).mean() > 0.3 and (panel > 200).mean() > 0.02


def test_live_without_a_display_serves_the_web_viewer_on_localhost(monkeypatch, small, capsys):
    from linefollow.viz import RerunRecorder

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        from rerun_web_screenshot import free_port
    finally:
        sys.path.pop(0)
    web, grpc = free_port(), free_port()
    env = RerunRecorder(gym.make("LineFollow-v1", **small), web_port=web, grpc_port=grpc)
    try:
        env.reset(seed=0)
        env.step(np.zeros(1, np.float32))
        assert env.url == (
            f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Frelay"
        )
        assert env.url in capsys.readouterr().err
        with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=30) as page:
            assert page.status == 200 and b"rerun" in page.read().lower()
    finally:
        env.close()
