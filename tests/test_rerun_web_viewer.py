"""Rerun's web viewer, served by a live RerunRecorder on a machine with no display, shows the
recording in headless Chromium (Debian's chromium and chromium-driver, driven by selenium):
scripts/rerun_web_screenshot.py, which drew docs/rerun-web-viewer.png."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _chromium_or_skip():
    if shutil.which("chromium") and shutil.which("chromedriver"):
        return
    if os.environ.get("LINEFOLLOW_REQUIRE_CHROMIUM"):
        pytest.fail("scripts/test.sh installed chromium, but chromium or chromedriver is missing")
    pytest.skip("needs Debian's chromium and chromium-driver (scripts/test.sh installs them)")


def test_the_served_web_viewer_draws_the_live_recording_in_headless_chromium(tmp_path):
    _chromium_or_skip()
    pytest.importorskip("selenium")
    from PIL import Image

    shot = tmp_path / "viewer.png"
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "rerun_web_screenshot.py"), str(shot),
         "--seconds", "4", "--wait", "30"],
        capture_output=True, text=True, timeout=240, check=True,
    )
    assert "title='Rerun Viewer' size=1280x800" in out.stdout, out.stdout + out.stderr
    assert "url=http://127.0.0.1:" in out.stdout  # served on localhost only
    img = np.asarray(Image.open(shot).convert("RGB"))
    assert img.shape == (800, 1280, 3)
