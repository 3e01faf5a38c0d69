"""A screenshot of Rerun's web viewer showing a live RerunRecorder recording, in headless Chromium.

    python scripts/rerun_web_screenshot.py docs/rerun-web-viewer.png

The recorder goes live with no display, so it serves the web viewer on localhost and prints its
URL; Debian's `chromium` and `chromium-driver` (driven by selenium) open that URL and, once the
viewer's WebAssembly has loaded and drawn (about 25 s on 2 cores, with the software rasterizer),
save the page. Prints the page title and the picture's size.
"""

from __future__ import annotations

import argparse
import os
import socket
import time
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def record_live(seconds: float) -> tuple[object, str]:
    """An episode of the paper's full system on the paper track under distractors, logged live;
    returns the open recorder (the data stays served while it lives) and the viewer's URL."""
    import gymnasium as gym
    from linefollow.policies import Reference
    from linefollow.viz import RerunRecorder

    os.environ.pop("DISPLAY", None)
    os.environ.pop("WAYLAND_DISPLAY", None)
    env = gym.make(
        "LineFollow-v1",
        track="paper",
        reference_law="paper",
        control_speed=True,
        control_pan=True,
        randomization={"line": {"crossing_rate_per_m": 0.5, "distractor_rate_per_m": 0.5}},
    )
    rec = RerunRecorder(env, web_port=free_port(), grpc_port=free_port())
    policy = Reference(rec)
    obs, info = rec.reset(seed=3)
    for _ in range(int(seconds / env.unwrapped.config["dt"])):
        obs, _, term, trunc, info = rec.step(policy(obs, info))
        if term or trunc:
            break
    assert rec.url is not None, "the recorder should serve the web viewer where there is no display"
    return rec, rec.url


def screenshot(url: str, out: Path, wait_s: float = 25.0, size: str = "1280,800") -> str:
    """Opens ``url`` in headless Chromium, waits ``wait_s``, saves the page to ``out``; returns the
    page title."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        f"--window-size={size}",
    ):
        opts.add_argument(flag)
    driver = webdriver.Chrome(options=opts, service=Service(CHROMEDRIVER))
    try:
        driver.get(url)
        time.sleep(wait_s)  # the viewer's WebAssembly loads, connects and draws
        out.parent.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(out))
        return str(driver.title)
    finally:
        driver.quit()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--seconds", type=float, default=12.0, help="of the episode logged")
    p.add_argument("--wait", type=float, default=25.0, help="seconds for the viewer to draw")
    a = p.parse_args()
    rec, url = record_live(a.seconds)
    try:
        title = screenshot(url, a.out, a.wait)
    finally:
        rec.close()  # type: ignore[attr-defined]
    from PIL import Image

    with Image.open(a.out) as im:
        print(f"title={title!r} size={im.size[0]}x{im.size[1]} url={url}")


if __name__ == "__main__":
    main()
