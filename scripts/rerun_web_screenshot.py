"""A screenshot of Rerun's web viewer showing a RerunRecorder recording, in headless Chromium.

    python scripts/rerun_web_screenshot.py docs/rerun-web-viewer.png

Records an episode of the paper's full system on the paper track under distractors to an .rrd
(RerunRecorder, JPEG frames), serves it with Rerun's own viewer server on localhost
(`rerun --serve-web --bind 127.0.0.1`), opens the page in Debian's `chromium` through
`chromium-driver` (selenium), waits for the viewer's WebAssembly to load and take the data in
(about a minute on 2 busy cores, with the software rasterizer) and saves the page. Prints the page
title and the picture's size.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import quote

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def record(path: Path, seconds: float) -> int:
    """Logs ``seconds`` of the episode to ``path``; returns the steps logged."""
    import gymnasium as gym
    from linefollow.policies import Reference
    from linefollow.viz import RerunRecorder

    env = gym.make(
        "LineFollow-v1",
        track="paper",
        reference_law="paper",
        control_speed=True,
        control_pan=True,
        randomization={"line": {"crossing_rate_per_m": 0.5, "distractor_rate_per_m": 0.5}},
    )
    rec = RerunRecorder(env, save=path, jpeg_quality=85)  # JPEG: a tenth of the data to load
    policy = Reference(rec)
    obs, info = rec.reset(seed=3)
    steps = 0
    for _ in range(int(seconds / env.unwrapped.config["dt"])):
        obs, _, term, trunc, info = rec.step(policy(obs, info))
        steps += 1
        if term or trunc:
            break
    rec.close()
    return steps


def screenshot(url: str, out: Path, wait_s: float, size: tuple[int, int] = (1280, 800)) -> str:
    """Opens ``url`` in headless Chromium, waits ``wait_s``, saves the page (``size`` pixels) to
    ``out``; returns the page title."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        f"--window-size={size[0]},{size[1]}",
    ):
        opts.add_argument(flag)
    driver = webdriver.Chrome(options=opts, service=Service(CHROMEDRIVER))
    try:
        # the page itself at this size (the window's would include the browser's frame)
        driver.execute_cdp_cmd(
            "Emulation.setDeviceMetricsOverride",
            {"width": size[0], "height": size[1], "deviceScaleFactor": 1, "mobile": False},
        )
        driver.get(url)
        time.sleep(wait_s)  # the viewer's WebAssembly loads, takes the data in and draws
        out.parent.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(out))
        return str(driver.title)
    finally:
        driver.quit()


def main() -> None:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--seconds", type=float, default=12.0, help="of the episode recorded")
    p.add_argument("--wait", type=float, default=60.0, help="seconds for the viewer to draw")
    a = p.parse_args()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    rrd = a.out.with_suffix(".rrd")
    steps = record(rrd, a.seconds)
    web, grpc = free_port(), free_port()
    viewer = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    server = subprocess.Popen(
        [viewer, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web)]
        + ["--port", str(grpc), str(rrd)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        # `rerun` on PATH is a Python wrapper that runs the viewer binary as its child: a session
        # of its own, so that ending it ends the binary too (terminate() alone orphaned it)
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{web}/?url=" + quote(f"rerun+http://127.0.0.1:{grpc}/proxy", safe="")
    try:
        time.sleep(2)  # the server binds
        title = screenshot(url, a.out, a.wait)
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=30)
        rrd.unlink()
    from PIL import Image

    with Image.open(a.out) as im:
        print(f"title={title!r} size={im.size[0]}x{im.size[1]} steps={steps} url={url}")


if __name__ == "__main__":
    main()
